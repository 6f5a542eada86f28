"""Run every benchmark, or those named on the command line (`python -m bench rig replay`); see BENCHES (and SLOW,
run only when named)."""

import sys

from . import (
    bench_cli,
    bench_codec,
    bench_controller,
    bench_decode,
    bench_fit,
    bench_plant,
    bench_realtime,
    bench_recorder,
    bench_replay,
    bench_rig,
    bench_sweep,
    bench_up,
    bench_valve,
)

BENCHES = {"codec": bench_codec.main, "valve": bench_valve.main, "controller": bench_controller.main,
           "plant": bench_plant.main, "rig": bench_rig.main, "recorder": bench_recorder.main,
           "replay": bench_replay.main, "decode": bench_decode.main, "up": bench_up.main,
           "sweep": bench_sweep.main, "cli": bench_cli.main, "fit": bench_fit.main}
SLOW = {"realtime": bench_realtime.main}   # ten minutes of wall time: only when named


def main(argv: list[str]) -> int:
    names = argv or list(BENCHES)
    known = {**BENCHES, **SLOW}
    unknown = [n for n in names if n not in known]
    if unknown:
        print(f"unknown benchmark(s): {', '.join(unknown)}; known: {', '.join(known)}", file=sys.stderr)
        return 2
    for name in names:
        print(f"== {name}")
        known[name]()
    return 0


sys.exit(main(sys.argv[1:]))
