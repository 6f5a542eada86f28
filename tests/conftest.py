"""Test-wide fixtures: every bus port a test opened is shut down after it."""

import pytest

from tests.runtime.helpers import OPEN


@pytest.fixture(autouse=True)
def _close_ports():
    yield
    while OPEN:
        OPEN.pop().close()
