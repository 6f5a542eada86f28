"""What the SocketCAN tests share: a tool they call, required in the test VM and skipped for elsewhere."""

import os
import shutil

import pytest

from tests.vcan.vm import IN_GUEST


def need(tool: str) -> str:
    """The path of `tool`; skip where it is missing, except in the test VM, which must have everything: there it
    fails."""
    path = shutil.which(tool)
    if path is None:
        message = f"{tool} not installed (can-utils)"
        if os.environ.get(IN_GUEST):
            pytest.fail(f"{message} in the test VM: tests/vcan/vm.py installs it on the host")
        pytest.skip(message)
    return path
