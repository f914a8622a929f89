import pytest

from latchopt import SensorDesign


@pytest.fixture(scope="session")
def design2():
    return SensorDesign.named("design2")


@pytest.fixture(scope="session")
def optimum():
    return SensorDesign.named("table4.4")
