"""Shared fixtures: seeded generators and the paper's objects."""

import os
import time

# One BLAS thread: results and run time do not depend on the machine's core count.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from assess.model import ArticulatedTruck, beam_preset  # noqa: E402


@pytest.fixture
def rng():
    return np.random.default_rng(20091)


@pytest.fixture(scope="session")
def truck():
    return ArticulatedTruck()


@pytest.fixture(scope="session")
def beam25():
    return beam_preset(25)


def _wait(pred, timeout):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.02)
    return False


@pytest.fixture
def wait_until():
    """wait_until(pred, timeout_s) -> whether pred() became true in time."""
    return _wait
