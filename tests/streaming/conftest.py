"""Shared helpers of the streaming tests."""

import time

import pytest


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
