"""The guest that brings vcan0 up: a command's exit status comes back, and a broken boot or a hang is an error."""

import os
import shutil
import sys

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


QEMU_ABORT = ('print("qemu-system-x86_64: ../hw/pci/msix.c:226: msix_table_mmio_write: Assertion `addr + size <= '
              'dev->msix_entries_nr * PCI_MSIX_ENTRY_SIZE\' failed.", flush=True); '
              'os.kill(os.getpid(), signal.SIGABRT)')


def _stand_in_qemu(tmp_path, monkeypatch, failures: int, failure: str = QEMU_ABORT) -> None:
    """A `qemu-system-x86_64` first on the PATH that fails `failures` times (by default as qemu 7.2 dies on its
    MSI-X assertion, which cannot be triggered on demand), then finishes as a guest that exits 7 would."""
    calls = tmp_path / "calls"
    fake = tmp_path / "qemu-system-x86_64"
    fake.write_text(f"""#!{sys.executable}
import os, signal, sys
from pathlib import Path
calls = Path({str(calls)!r})
n = int(calls.read_text()) + 1 if calls.exists() else 1
calls.write_text(str(n))
if n <= {failures}:
    {failure}
status = sys.argv[sys.argv.index("-serial", sys.argv.index("-serial") + 1) + 1].removeprefix("file:")
Path(status).write_text("cranehil-vm-exit 7\\n")
""")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ['PATH']}")


def test_a_qemu_that_aborts_on_its_own_assertion_is_booted_once_more(tmp_path, monkeypatch, capfd):
    _stand_in_qemu(tmp_path, monkeypatch, failures=1)
    assert vm.run(["true"], timeout_s=60) == 7
    assert "booting the guest again" in capfd.readouterr().err
    assert (tmp_path / "calls").read_text() == "2"


def test_a_qemu_that_aborts_again_is_an_error(tmp_path, monkeypatch):
    _stand_in_qemu(tmp_path, monkeypatch, failures=2)
    with pytest.raises(vm.VmError, match="qemu aborted on an assertion of its own"):
        vm.run(["true"], timeout_s=60)
    assert (tmp_path / "calls").read_text() == "2"


@pytest.mark.parametrize("failure", [
    'print("E   AssertionError: assert 1 == 2", flush=True); sys.exit(1)',   # the guest's own test failed
    'print("Assertion `x\' failed.", flush=True); os.kill(os.getpid(), signal.SIGABRT)',   # not qemu's words
    'print("qemu-system-x86_64: ../hw/pci/msix.c:226: f: Assertion `x\' failed.", flush=True); sys.exit(1)'])
def test_any_other_failure_is_not_booted_again(tmp_path, monkeypatch, failure):
    _stand_in_qemu(tmp_path, monkeypatch, failures=1, failure=failure)
    with pytest.raises(vm.VmError, match="without an exit status"):
        vm.run(["true"], timeout_s=60)
    assert (tmp_path / "calls").read_text() == "1"
