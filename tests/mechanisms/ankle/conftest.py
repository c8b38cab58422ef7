import numpy as np
import pytest

from rehabkit.mechanisms.ankle.geometry import load_ankle


@pytest.fixture(scope="session")
def table41():
    return load_ankle("table-4.1")


@pytest.fixture(scope="session")
def prototype():
    return load_ankle("prototype")


def deg(*values):
    return np.radians(np.array(values, dtype=float))
