"""Shared fixtures."""

import numpy as np
import pytest

from drake_flight.multirotor.vehicle import control_matrices, load_vehicle


@pytest.fixture(scope="session")
def hexarotor():
    """The paper's Table 1 hexarotor (shipped model) and its F, M."""
    vehicle = load_vehicle("tilted_hexarotor")
    F, M = control_matrices(vehicle)
    return vehicle, F, M


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
