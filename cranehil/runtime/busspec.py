"""Bus names the python-can way, and opening them.

A bus is named `interface[:channel]`: `virtual` or `virtual:NAME` (python-can's
in-process bus, the embedded default), `socketcan:vcan0`, `slcan:/dev/ttyACM0`
(pyserial; `@BITRATE` may follow the device), `pcan:PCAN_USBBUS1`, and anything
else python-can opens. `default` (or `None`) means python-can's own configuration
(environment variables `CAN_INTERFACE`, `CAN_CHANNEL`, `CAN_BITRATE` or `can.rc`).
"""

from __future__ import annotations

import errno
from dataclasses import dataclass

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
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise BusSpecError(f"cannot open bus {spec}: {exc}{_hint(spec, exc)}") from exc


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
