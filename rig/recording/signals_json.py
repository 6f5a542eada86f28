"""The decoded channels: a tick's decoded messages on one bus as one JSON object on `/<bus>/signals`.

`{"ShoulderAngle": {"source": 161, "ShoulderAngle": 0.5273, ...}, "ValveStatus_0": {...}}`:
each DBC message decoded in the tick is a member, keyed by its name, with its
sender's address and its values printed at the signal's resolution (0.6485,
not 0.6485000000000001). A message that comes twice in a tick (DM1 from two
senders) starts a second object at the same log time. The JSON schema,
generated from the DBC, describes every member and signal (unit, comment,
value table), so Foxglove offers and plots `/machine/signals.ShoulderAngle.ShoulderAngle`.
One message per tick and bus rather than per frame, because MCAP's message
index costs 16 B a message, uncompressed: more than a compressed frame.
"""

from __future__ import annotations

import json
import operator
from collections.abc import Callable

import numpy as np

from cranehil.dbc.codec import Codec, MessageSpec, SignalSpec

TOPIC = "signals"


def _decimals(spec: SignalSpec) -> int | None:
    """The decimals that print every value of an integer-coded signal exactly (raw × scale + offset), or None."""
    if spec.is_float:
        return None
    for d in range(13):
        if all(abs(x * 10**d - round(x * 10**d)) <= 1e-9 * max(1.0, abs(x * 10**d)) for x in (spec.scale, spec.offset)):
            return d
    return None


def _field(spec: SignalSpec) -> str:
    d = _decimals(spec)
    return f'"{spec.name}":' + ("%s" if _single(spec) else "%r" if d is None else f"%.{d}f")


def _single(spec: SignalSpec) -> bool:
    """An IEEE single-precision signal: its value printed as the shortest text that is that float32."""
    return spec.is_float and spec.length == 32


def _float32(value: float) -> str:
    return str(np.float32(value))   # numpy: the shortest digits that are this float32, e.g. 0.0008, 1.0164705e-08


def values_serializer(spec: MessageSpec) -> Callable[[int | None, dict[str, float]], bytes]:
    """A decoded message's member: `"Name":{"source":…,"Signal":…}`; a fixed template unless the signals present
    depend on a multiplexer. Every value at its signal's resolution: a scaled integer with the decimals of its
    scale, a float32 by its own shortest digits (not the float64's 0.0007999999797903001)."""
    head = f'"{spec.name}":'
    singles = {s.name for s in spec.signals if _single(s)}
    if spec.multiplexer is not None:
        return lambda source, values: (head + json.dumps(
            {"source": source, **{k: float(_float32(v)) if k in singles else v for k, v in values.items()}},
            separators=(",", ":"))).encode()
    names = [s.name for s in spec.signals]
    template = head + '{"source":%s,' + ",".join(_field(s) for s in spec.signals) + "}"
    if singles:
        convert = [_float32 if n in singles else None for n in names]
        return lambda source, values: (template % ("null" if source is None else source, *(
            values[n] if f is None else f(values[n]) for n, f in zip(names, convert, strict=True)))).encode()
    pick = operator.itemgetter(*names)
    if len(names) == 1:
        return lambda source, values: (template % ("null" if source is None else source, pick(values))).encode()
    return lambda source, values: (template % ("null" if source is None else source, *pick(values))).encode()


def tick_objects(members: list[tuple[str, bytes]]) -> list[bytes]:
    """A tick's members (name, serialized) as JSON objects, a new object whenever a name comes again."""
    objects, parts, names = [], [], set()
    for name, member in members:
        if name in names:
            objects.append(b"{" + b",".join(parts) + b"}")
            parts, names = [], set()
        parts.append(member)
        names.add(name)
    if parts:
        objects.append(b"{" + b",".join(parts) + b"}")
    return objects


def _message_schema(spec: MessageSpec) -> dict:
    props: dict = {"source": {"type": ["integer", "null"], "description": "sender's J1939 source address"}}
    for s in spec.signals:
        desc = s.comment + (f" [{s.unit}]" if s.unit else "")
        if s.choices:
            desc += " (" + ", ".join(f"{k} {v}" for k, v in sorted(s.choices.items())) + ")"
        props[s.name] = {"type": "number", "description": desc}
    return {"type": "object", "description": spec.comment or spec.name, "properties": props}


def bus_schema(bus: str, codec: Codec) -> dict:
    """The JSON schema of `/<bus>/signals`: a member per DBC message, each present in the ticks it was sent in."""
    return {"title": f"cranehil.{bus}.signals", "type": "object",
            "properties": {spec.name: _message_schema(spec) for spec in codec.messages.values()}}
