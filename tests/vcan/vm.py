"""Run a command inside a small qemu guest whose kernel has SocketCAN: vcan0, vcan1 and four CAN controllers.

Where the host kernel has no CAN (this machine, many containers and WSL), the
SocketCAN tests run here instead: a stock Debian kernel (its .deb unpacked, no
install), a busybox initramfs that loads virtio, 9p, overlay, can, can-raw,
can-bcm, can-j1939, can-dev, vcan, sja1000, kvaser_pci and slcan, the host's
root shared read-only over virtio-9p under a tmpfs overlay, no network device,
software emulation (TCG; KVM here is PVM, where a stock kernel crawls). The
command runs in the host's root with the same working directory; its exit
status comes back over a second serial port. A boot that fails, a guest whose
interfaces cannot be brought up, or a guest that hangs ends with a clear
error, never a green run.

Besides vcan0 and vcan1 (virtual, as before) the guest has real CAN
controllers: qemu's SJA1000 emulation behind a Kvaser PCIcan (`kvaser_pci`,
one controller a card), two cards on each of two emulated buses (qemu
`can-bus` objects), driven by the kernel's sja1000/kvaser_pci drivers and
brought up as a real interface would be:

    interface  PCI slot   emulated bus       set up as
    can0       00:10.0    cranehil-machine   bitrate 250000 restart-ms 100, up
    can1       00:11.0    cranehil-machine   bitrate 250000 restart-ms 100, up
    can2       00:12.0    cranehil-rig       bitrate 1000000 restart-ms 100, up
    can3       00:13.0    cranehil-rig       bitrate 1000000 restart-ms 100, up

Each card sits at a fixed PCI slot, and the guest names the interface by the
slot it finds it at (/sys/bus/pci/devices/0000:00:SS.0/net/), not by probe
order, so the mapping above holds whatever order the kernel probes in. The
command sees it as CRANEHIL_CAN_MACHINE=can0,can1 and CRANEHIL_CAN_RIG=can2,can3
(`CAN_INTERFACES` here). devpts is mounted, so ptys work (slcanpty, pty.openpty).
What the emulation models and what it does not: tests/vcan/test_can_controllers.py
(in short: a frame crosses its own emulated bus, echoed to the sender, but the
instant it is written, at any bitrate: no bus time, no ACK, no error counts or
states, so never bus-off; a burst can overrun a receiver's 64-byte FIFO).

    python -m tests.vcan.vm [--timeout S] -- COMMAND...
"""

from __future__ import annotations

import argparse
import gzip
import io
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

KERNEL_PACKAGE = "linux-image-6.1.0-58-amd64"
KERNEL_VERSION = "6.1.0-58-amd64"
MODULES = ["virtio_ring", "virtio", "virtio_pci_legacy_dev", "virtio_pci_modern_dev", "virtio_pci", "netfs",
           "fscache", "9pnet", "9pnet_virtio", "9p", "overlay", "can", "can-raw", "can-bcm", "can-j1939", "can-dev",
           "vcan", "sja1000", "kvaser_pci", "slcan"]   # in dependency order (insmod has no modules.dep)
# The emulated controllers: bus name -> (bitrate, [(interface, PCI slot of its kvaser_pci card), ...]).
CAN_BUSES = {"machine": (250_000, [("can0", 0x10), ("can1", 0x11)]),
             "rig": (1_000_000, [("can2", 0x12), ("can3", 0x13)])}
CAN_RESTART_MS = 100
CAN_INTERFACES = {bus: [name for name, _ in cards] for bus, (_, cards) in CAN_BUSES.items()}
CAN_ENV = {bus: f"CRANEHIL_CAN_{bus.upper()}" for bus in CAN_BUSES}   # in the guest: "can0,can1"
SETUP_ERROR = "cranehil-vm-setup-error"   # on the status port: the guest's interfaces could not be brought up
HOST_PACKAGES = {"qemu-system-x86_64": "qemu-system-x86", "busybox": "busybox-static", "cpio": "cpio",
                 "candump": "can-utils"}   # the guest runs the host's root: what the tests call must be on it
IN_GUEST = "CRANEHIL_IN_VM"   # set in the guest: there a test that lacks a tool fails instead of skipping
KERNEL_LINE = re.compile(rb"^\s*\[\s*\d+\.\d+\]")
QEMU_ATTEMPTS = 2   # boots of a guest whose qemu aborted on its own assertion
QEMU_ASSERTION = re.compile(rb"^qemu-system-\S+: .*Assertion `.*' failed\.", re.MULTILINE)   # glibc's words
CACHE = Path(os.environ.get("CRANEHIL_VM_CACHE", Path.home() / ".cache" / "cranehil-vm"))


class VmError(RuntimeError):
    """The guest could not be prepared, did not boot, or did not finish in time."""


class QemuAborted(VmError):
    """qemu itself died on an assertion (its bug, not the guest's)."""


def _ensure_host_tools() -> None:
    missing = [pkg for cmd, pkg in HOST_PACKAGES.items() if shutil.which(cmd) is None]
    if not missing:
        return
    if os.geteuid() != 0:
        raise VmError(f"missing host packages {' '.join(missing)} (install them, or run as root)")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", *missing]):
        if subprocess.run(cmd, env=env, capture_output=True, check=False).returncode != 0:
            raise VmError(f"could not install {' '.join(missing)} with apt-get")


def _ensure_kernel() -> Path:
    """Unpack the Debian kernel package once into the cache; return its root."""
    root = CACHE / KERNEL_PACKAGE
    if (root / "boot" / f"vmlinuz-{KERNEL_VERSION}").exists():
        return root
    CACHE.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=CACHE) as tmp:
        proc = subprocess.run(["apt-get", "download", "-q", KERNEL_PACKAGE], cwd=tmp, capture_output=True, text=True,
                              check=False)
        debs = list(Path(tmp).glob("*.deb"))
        if proc.returncode != 0 or not debs:
            raise VmError(f"apt-get download {KERNEL_PACKAGE} failed: {proc.stderr.strip()[-300:]}")
        staging = Path(tmp) / "root"
        subprocess.run(["dpkg-deb", "-x", str(debs[0]), str(staging)], check=True)
        staging.rename(root)
    return root


INIT = r"""#!/bin/busybox sh
/bin/busybox --install -s /bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
for m in {modules}; do insmod /modules/$m.ko || echo "insmod $m failed"; done
mkdir -p /host /rw /merged
mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=262144,cache=loose hostroot /host || echo "9p mount failed"
mount -t tmpfs -o size=1g tmpfs /rw
mkdir -p /rw/upper /rw/work
mount -t overlay overlay -o lowerdir=/host,upperdir=/rw/upper,workdir=/rw/work /merged || echo "overlay failed"
mount -t proc proc /merged/proc
mount -t sysfs sys /merged/sys
mount -t devtmpfs dev /merged/dev
mkdir -p /merged/dev/shm /merged/dev/pts
mount -t tmpfs -o size=256m tmpfs /merged/dev/shm
mount -t devpts -o ptmxmode=0666 devpts /merged/dev/pts
mount -t tmpfs tmpfs /merged/run
cp /run-cmd.sh /merged/run/cranehil-cmd.sh
chroot /merged /bin/sh /run/cranehil-cmd.sh
echo "cranehil-vm-exit $?" > /dev/ttyS1
sync
poweroff -f
"""


def _initramfs(kernel_root: Path, command: list[str], cwd: str, env: dict[str, str], out: Path) -> None:
    mods = kernel_root / "lib" / "modules" / KERNEL_VERSION / "kernel"
    found = {p.name.removesuffix(".ko"): p for p in mods.rglob("*.ko")}
    missing = [m for m in MODULES if m not in found]
    if missing:
        raise VmError(f"kernel modules missing from {KERNEL_PACKAGE}: {', '.join(missing)}")
    exports = "".join(f"export {k}={shlex.quote(v)}\n" for k, v in env.items())
    run_cmd = ("#!/bin/sh\n" + exports + _interfaces_script()
               + f"cd {shlex.quote(cwd)}\n{shlex.join(command)}\n")
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        for d in ("bin", "proc", "sys", "dev", "modules"):
            (t / d).mkdir()
        shutil.copy(shutil.which("busybox"), t / "bin" / "busybox")
        for m in MODULES:
            shutil.copy(found[m], t / "modules" / f"{m}.ko")
        (t / "init").write_text(INIT.format(modules=" ".join(MODULES)))
        (t / "init").chmod(0o755)
        (t / "run-cmd.sh").write_text(run_cmd)
        files = subprocess.run(["find", "."], cwd=t, capture_output=True, text=True, check=True).stdout
        archive = subprocess.run(["cpio", "-o", "-H", "newc", "--quiet"], cwd=t, input=files.encode(),
                                 capture_output=True, check=True).stdout
    out.write_bytes(gzip.compress(archive, 1))


def _interfaces_script() -> str:
    """Shell lines that bring vcan0/vcan1 and the emulated controllers up (named by PCI slot, see the module's
    docstring) and export CRANEHIL_CAN_*; any step that fails reports on the status port and ends the guest."""
    lines = [f'fail() {{ echo "{SETUP_ERROR} $*" > /dev/ttyS1; echo "vcan vm: $*" >&2; exit 3; }}',
             "ip link set up lo || fail 'could not bring the loopback interface up'",   # Dask's workers use it
             "ip link add dev vcan0 type vcan && ip link set up vcan0 || fail 'could not bring vcan0 up'",
             "ip link add dev vcan1 type vcan && ip link set up vcan1 || fail 'could not bring vcan1 up'"]
    cards = [(name, slot, bitrate) for bitrate, pairs in CAN_BUSES.values() for name, slot in pairs]
    for i, (name, slot, _) in enumerate(cards):   # first aside, so that no final name is taken by another card
        sysfs = f"/sys/bus/pci/devices/0000:00:{slot:02x}.0/net"
        lines.append(f"n=$(ls {sysfs} 2>/dev/null); [ -n \"$n\" ] || fail 'no CAN interface at PCI slot "
                     f"00:{slot:02x}.0 (kvaser_pci for {name})'")
        lines.append(f"ip link set dev \"$n\" name cranehil-t{i} || fail 'could not rename '\"$n\"")
    for i, (name, _, bitrate) in enumerate(cards):
        lines.append(f"ip link set dev cranehil-t{i} name {name} && ip link set {name} type can bitrate {bitrate} "
                     f"restart-ms {CAN_RESTART_MS} && ip link set up {name} || fail 'could not bring {name} up'")
    lines += [f"export {CAN_ENV[bus]}={','.join(names)}" for bus, names in CAN_INTERFACES.items()]
    return "\n".join(lines) + "\n"


def run(command: list[str], timeout_s: float = 900.0, memory_mb: int = 2048) -> int:
    """Run `command` in the guest from the current directory; return its exit status. A guest whose qemu
    aborted on one of its own assertions (qemu 7.2 under TCG, rarely: `msix_table_mmio_write`) is booted once
    more, with `timeout_s` again: that is the emulator's bug, not the command's."""
    _ensure_host_tools()
    kernel_root = _ensure_kernel()
    keep = {k: v for k, v in os.environ.items() if k in ("PATH", "HOME", "LANG", "PYTHONPATH", "CI", "VIRTUAL_ENV",
                                                                  "XDG_CACHE_HOME")}
    keep[IN_GUEST] = "1"
    keep["NUMBA_CPU_NAME"] = "generic"   # the guest's CPU is not the host's: code (and a cache) both can run
    for _ in range(QEMU_ATTEMPTS - 1):
        try:
            return _boot(kernel_root, command, keep, timeout_s, memory_mb)
        except QemuAborted as exc:
            print(f"vcan vm: {exc}; booting the guest again", file=sys.stderr)
    return _boot(kernel_root, command, keep, timeout_s, memory_mb)


def _boot(kernel_root: Path, command: list[str], env: dict[str, str], timeout_s: float, memory_mb: int) -> int:
    """One guest: boot it, run `command`, return its exit status."""
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        _initramfs(kernel_root, command, os.getcwd(), env, t / "initrd.gz")
        status = t / "status.txt"
        qemu = ["qemu-system-x86_64", "-machine", "q35,accel=tcg", "-cpu", "max", "-smp", "2", "-m", str(memory_mb),
                "-kernel", str(kernel_root / "boot" / f"vmlinuz-{KERNEL_VERSION}"), "-initrd", str(t / "initrd.gz"),
                "-append", "console=ttyS0 panic=-1 quiet loglevel=3", "-nic", "none", "-display", "none",
                "-no-reboot", "-monitor", "none",
                "-virtfs", "local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap",
                "-serial", "stdio", "-serial", f"file:{status}", *_can_devices()]
        returncode, console = _qemu(qemu, timeout_s)
        text = status.read_text(errors="replace") if status.exists() else ""
        for line in text.splitlines():
            if line.startswith(SETUP_ERROR):
                raise VmError(f"the guest's interfaces could not be brought up: {line[len(SETUP_ERROR):].strip()}")
        for line in text.splitlines():
            if line.startswith("cranehil-vm-exit "):
                return int(line.split()[1])
        tail = console.decode(errors="replace")[-2000:]
        if returncode == -signal.SIGABRT and QEMU_ASSERTION.search(console):
            raise QemuAborted(f"qemu aborted on an assertion of its own; console tail:\n{tail}")
        raise VmError(f"guest ended without an exit status (qemu exit {returncode}); console tail:\n{tail}")


def _can_devices() -> list[str]:
    """qemu's arguments for the emulated buses and their kvaser_pci cards, each at its fixed PCI slot."""
    args = []
    for bus, (_, cards) in CAN_BUSES.items():
        args += ["-object", f"can-bus,id=cranehil-{bus}"]
        for _, slot in cards:
            args += ["-device", f"kvaser_pci,canbus=cranehil-{bus},addr={slot:02x}.0"]
    return args


def _qemu(cmd: list[str], timeout_s: float) -> tuple[int, bytes]:
    """Run qemu, echoing the guest's console as it comes (a silent guest must not block the time-out); its exit
    status and everything it printed."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    out = io.BytesIO()

    def pump() -> None:
        for line in iter(proc.stdout.readline, b""):
            out.write(line)
            if not KERNEL_LINE.match(line):  # kernel messages only in what is returned (an error's tail)
                sys.stdout.buffer.write(line)
                sys.stdout.flush()

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise VmError(f"guest did not finish within {timeout_s:g} s") from None
    finally:
        reader.join(5)
    return proc.returncode, out.getvalue()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds before the guest is killed")
    parser.add_argument("command", nargs=argparse.REMAINDER)
    args = parser.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("give the command to run after --")
    try:
        return run(command, args.timeout)
    except VmError as exc:
        print(f"vcan vm: error: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
