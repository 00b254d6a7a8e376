# rosdep keys for the PyPI-only dependencies of package.xml. Add this file to
# rosdep's sources (see README, "Lab use"):
#   echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-airground.list
#   rosdep update
python3-cvxpy-pip:
  debian:
    pip:
      packages: [cvxpy]
  ubuntu:
    pip:
      packages: [cvxpy]
python3-clarabel-pip:
  debian:
    pip:
      packages: [clarabel]
  ubuntu:
    pip:
      packages: [clarabel]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
