"""Python set-up of the airground_formation library; catkin calls it through catkin_python_setup()."""

from setuptools import setup

from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=["airground_formation"] + ["airground_formation." + layer for layer in (
        "analysis", "cli", "core", "jammer", "ros", "station", "study", "stub", "synthesis")],
    package_dir={"": "src"},
))
