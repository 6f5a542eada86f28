"""Bus names the python-can way, and opening them.

A bus is named `interface[:channel]`: `virtual` or `virtual:NAME` (python-can's
in-process bus, the embedded default), `socketcan:vcan0`, `slcan:/dev/ttyACM0`
(pyserial; `@BITRATE` may follow the device), `pcan:PCAN_USBBUS1`, and anything
else python-can opens. `default` (or `None`) means python-can's own configuration
(environment variables `CAN_INTERFACE`, `CAN_CHANNEL`, `CAN_BITRATE` or `can.rc`).
A SocketCAN interface is checked before it is opened: one that is down, or a
real controller at another bit rate than the bus's DBC, is refused with the
`ip` command that fixes it (`check_interface`).
"""

from __future__ import annotations

import errno
import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

import can


class BusSpecError(ValueError):
    """A bus name that cannot be parsed or opened."""


@dataclass(frozen=True)
class BusSpec:
    interface: str | None
    channel: str | None
    bitrate: int | None = None

    def __str__(self) -> str:
        if self.interface is None:
            return "python-can default configuration"
        return f"{self.interface}:{self.channel}" if self.channel else self.interface


def parse_bus_spec(text: str | None, default_channel: str | None = None) -> BusSpec:
    """Parse a bus name; a bare `virtual` gets `default_channel` (one per bus role)."""
    if text is None or text in ("", "default"):
        return BusSpec(None, None)
    interface, _, channel = text.partition(":")
    interface = interface.strip().lower()
    if not interface:
        raise BusSpecError(f"bus {text!r}: missing interface before ':'")
    if interface not in can.VALID_INTERFACES:
        known = ", ".join(sorted(can.VALID_INTERFACES))
        raise BusSpecError(f"bus {text!r}: unknown python-can interface {interface!r} (known: {known})")
    bitrate = None
    if "@" in channel:
        channel, _, rate = channel.rpartition("@")
        try:
            bitrate = int(rate)
        except ValueError:
            raise BusSpecError(f"bus {text!r}: bitrate {rate!r} is not an integer") from None
    if interface == "virtual" and not channel:
        channel = default_channel or "cranehil"
    if interface in ("socketcan", "slcan", "serial") and not channel:
        raise BusSpecError(f"bus {text!r}: {interface} needs a channel, e.g. {interface}:vcan0")
    return BusSpec(interface, channel or None, bitrate)


def open_bus(spec: BusSpec, bitrate: int | None = None) -> can.BusABC:
    """Open a python-can bus; errors name the bus and say what went wrong."""
    kwargs: dict = {}
    if spec.interface is not None:
        kwargs["interface"] = spec.interface
    if spec.channel is not None:
        kwargs["channel"] = spec.channel
    rate = spec.bitrate or bitrate
    if spec.interface in ("slcan", "serial", "pcan", "kvaser", "vector", "ixxat", "gs_usb") and rate:
        kwargs["bitrate"] = rate
    if spec.interface == "virtual":
        kwargs["preserve_timestamps"] = True
    if spec.interface == "socketcan" and spec.channel:
        check_interface(spec.channel, rate)
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise BusSpecError(f"cannot open bus {spec}: {exc}{_hint(spec, exc)}") from exc


IFF_UP = 0x1
SYS_NET = Path("/sys/class/net")


def check_interface(name: str, bitrate: int | None) -> None:
    """Refuse a SocketCAN interface that cannot carry the run, before anything opens it: one that is down (a real
    controller cannot be brought up without a bit rate), or a real controller (type `can`) at another bit rate
    than the bus's. A missing interface is left to python-can's error (with its hint)."""
    flags = SYS_NET / name / "flags"
    if not flags.exists():
        return
    up = int(flags.read_text(), 16) & IFF_UP
    if up and not bitrate:
        return
    kind, actual = link_kind_and_bitrate(name)
    if not up:
        how = (f"ip link set {name} type can bitrate {bitrate or 250000} restart-ms 100 && ip link set up {name}"
               if kind == "can" else f"ip link set up {name}")
        raise BusSpecError(f"bus socketcan:{name}: the interface is down (bring it up: `{how}`)")
    if kind == "can" and bitrate and actual != bitrate:
        raise BusSpecError(f"bus socketcan:{name}: the controller runs at {actual or 'no'} bit/s, the bus's DBC says "
                           f"{bitrate} (`ip link set {name} down && ip link set {name} type can bitrate {bitrate} "
                           f"restart-ms 100 && ip link set up {name}`)")


def link_kind_and_bitrate(name: str) -> tuple[str | None, int | None]:
    """The interface's link kind (`can`, `vcan`, ...) and a CAN controller's bit rate, from `ip -details -json`;
    (None, None) where iproute2 cannot say."""
    try:
        out = subprocess.run(["ip", "-details", "-json", "link", "show", "dev", name], capture_output=True, text=True,
                             timeout=10, check=False)
        info = json.loads(out.stdout)[0].get("linkinfo", {})
    except (OSError, subprocess.TimeoutExpired, ValueError, IndexError):
        return None, None
    timing = info.get("info_data", {}).get("bittiming", {})
    return info.get("info_kind"), timing.get("bitrate")


def _hint(spec: BusSpec, exc: BaseException) -> str:
    """What to do about the usual reasons a SocketCAN bus does not open."""
    if spec.interface != "socketcan":
        return ""
    code = getattr(exc, "errno", None) or getattr(exc.__cause__, "errno", None)
    text = str(exc)
    if code == errno.EAFNOSUPPORT or "Address family not supported" in text:
        return (" (this kernel has no SocketCAN: load it with `modprobe can_raw vcan`, or run in the test VM: "
                "`python -m tests.vcan.vm -- COMMAND`)")
    if code == errno.ENODEV or "No such device" in text:
        return (f" (no interface {spec.channel}: for a virtual one, `ip link add dev {spec.channel} type vcan && "
                f"ip link set up {spec.channel}`)")
    return ""
