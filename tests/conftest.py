"""Suite-wide settings the tests ask for explicitly."""

import sys

import pytest

from servotween.sim.emulator.emulator import SWITCH_INTERVAL_S


@pytest.fixture(autouse=True, scope="session")
def _prompt_emulator_replies():
    """Many tests run the Dynamixel emulator in a thread beside the SDK's busy-polling host thread: a short
    switch interval keeps its replies prompt (the emulator itself leaves the process's setting alone)."""
    previous = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    yield
    sys.setswitchinterval(previous)
