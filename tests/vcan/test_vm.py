"""The guest that brings vcan0 up: a command's exit status comes back, and a broken boot or a hang is an error."""

import os
import shutil

import pytest

from tests.vcan import vm

CAN_RUN_VM = shutil.which("qemu-system-x86_64") is not None or os.geteuid() == 0
pytestmark = [pytest.mark.slow, pytest.mark.skipif(not CAN_RUN_VM, reason="needs qemu, or root to install it")]


def test_exit_status_and_vcan_interfaces_come_back(capfd):
    assert vm.run(["sh", "-c", "ip -br link show vcan0 && ip -br link show vcan1 && exit 5"], timeout_s=300) == 5
    out = capfd.readouterr().out
    assert "vcan0" in out and "vcan1" in out and "UP" in out


def test_a_guest_that_dies_at_boot_is_an_error_not_a_green_run(monkeypatch):
    monkeypatch.setattr(vm, "INIT", "#!/bin/busybox sh\nexit 0\n")  # init exits: the kernel panics
    with pytest.raises(vm.VmError, match="without an exit status"):
        vm.run(["true"], timeout_s=300)


def test_a_hanging_guest_is_killed_with_a_clear_error():
    with pytest.raises(vm.VmError, match="did not finish within 25 s"):
        vm.run(["sleep", "600"], timeout_s=25)
