import numpy as np
import pytest

from rehabkit.mechanisms.ankle.geometry import load_geometry


@pytest.fixture(scope="session")
def table41():
    return load_geometry("table-4.1")


@pytest.fixture(scope="session")
def prototype():
    return load_geometry("prototype")


def deg(*values):
    return np.radians(np.array(values, dtype=float))
