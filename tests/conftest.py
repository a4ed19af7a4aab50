import pytest

from aresim import vehicle
from aresim.flight import simulate


@pytest.fixture(scope="session")
def veh():
    return vehicle.load()


@pytest.fixture(scope="session")
def nominal_flight(veh):
    return simulate(veh)


@pytest.fixture(scope="session")
def design_wind_flight():
    return simulate(vehicle.load(wind="design"))
