"""Per-frame codec cost: cranehil's codec against plain cantools encode/decode on the same frames.

Every message of both DBCs with mid-range values; each side encodes and
decodes the same frames (cantools by its DBC frame id with choices off, the
fastest way to call it). Best of five rounds.
"""

import time

import cantools

from cranehil.dbc import MACHINE_DBC, RIG_DBC
from cranehil.dbc.codec import machine_codec, rig_codec

ROUNDS = 5
REPEAT = 200


def _values(spec):
    values, mux = {}, None
    if spec.multiplexer is not None:
        mux = min(spec.mux_values)
        values[spec.multiplexer.name] = mux
    for s in spec.signals:
        if s.is_multiplexer or s.name == "Checksum" or (s.mux_ids is not None and mux not in s.mux_ids):
            continue
        v = (s.minimum + s.maximum) / 2
        values[s.name] = v if s.is_float else round((v - s.offset) / s.scale) * s.scale + s.offset
    return values


def _best_interleaved(fns) -> list[float]:
    """Best time of each function over ROUNDS, the functions taking turns so load spikes hit all alike."""
    best = [float("inf")] * len(fns)
    for _ in range(ROUNDS):
        for i, fn in enumerate(fns):
            t = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - t)
    return best


def main() -> None:
    cases = []
    for codec, path in ((machine_codec(), MACHINE_DBC), (rig_codec(), RIG_DBC)):
        db = cantools.database.load_file(str(path))
        for spec in codec.messages.values():
            values = _values(spec)
            data = codec.encode(spec.name, values)
            ct_values = {**values, **({"Checksum": data[spec.checksum_byte]} if spec.checksum_byte is not None else {})}
            cases.append((codec, spec, values, data, db.get_message_by_name(spec.name), ct_values))
    n = len(cases) * REPEAT

    def ours_encode():
        for _ in range(REPEAT):
            for codec, spec, values, _, _, _ in cases:
                codec.encode(spec.name, values)

    def ours_decode():
        for _ in range(REPEAT):
            for codec, spec, _, data, _, _ in cases:
                codec.decode(spec.frame_id, data, spec.is_extended)

    def ct_encode():
        for _ in range(REPEAT):
            for _, _, _, _, msg, ct_values in cases:
                msg.encode(ct_values, strict=False)

    def ct_decode():
        for _ in range(REPEAT):
            for _, _, _, data, msg, _ in cases:
                msg.decode(data, decode_choices=False)

    oe, od, ce, cd = (t / n * 1e6 for t in _best_interleaved([ours_encode, ours_decode, ct_encode, ct_decode]))
    print(f"messages: {len(cases)}, frames per round: {n}")
    print(f"encode: cranehil {oe:6.2f} us/frame   cantools {ce:6.2f} us/frame   ratio {ce / oe:5.2f}x faster")
    print(f"decode: cranehil {od:6.2f} us/frame   cantools {cd:6.2f} us/frame   ratio {cd / od:5.2f}x faster")
    print("(cranehil also computes/verifies the checksum, range-checks every signal and matches J1939 PGNs;"
          " cantools here does none of that)")
