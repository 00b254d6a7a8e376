"""Shared fixtures of the test suite."""

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, "src")
if SRC not in sys.path:
    sys.path.insert(0, SRC)

CONFIG = os.path.join(ROOT, "config")


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def sim_config():
    from airground_formation.synthesis.gains import load_gains_config
    return load_gains_config(os.path.join(CONFIG, "gains_simulation.yaml"))


@pytest.fixture(scope="session")
def exp_config():
    from airground_formation.synthesis.gains import load_gains_config
    return load_gains_config(os.path.join(CONFIG, "gains_experiment.yaml"))
