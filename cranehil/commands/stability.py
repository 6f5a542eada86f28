"""`cranehil stability`: the coupled joint loops' robust stability over the envelope (Münzer ch. 4).

Prints, per direction, how many grid points are nominally stable, stable at
every corner of the estimation-error box, and proven robust by the four
Kharitonov polynomials, the worst margin and the configurations with a real
(corner) instability; `--plot` draws the Kharitonov roots of every point
(Münzer fig. 4.7-4.9). Exit status 1 when any corner of the error box is
unstable somewhere in the envelope, so that a gain change can be gated in CI.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from cranehil.commands import check_output, summary
from cranehil.gateway.joint_loop import KI_PER_S2, KP_PER_S, KP_PER_S_PER_HZ
from cranehil.runtime.strict_json import emit_json
from cranehil.tools.envelope import ENVELOPE

if TYPE_CHECKING:
    from cranehil.tools.stability import Checked

from .identify import add_grid_options, grid_of


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("stability", help=summary("stability"))
    p.add_argument("--crane", default="hmf680", help="crane set (bundled name or TOML path)")
    add_grid_options(p, ENVELOPE)
    p.add_argument("--estimation-error", type=float, default=0.2,
                   help="relative error of the flow-gain, geometry and frequency estimates (default 0.2)")
    p.add_argument("--kp", type=float, default=KP_PER_S, help=f"position-loop gain, 1/s (default {KP_PER_S})")
    p.add_argument("--ki", type=float, default=KI_PER_S2, help=f"integral gain, 1/s² (default {KI_PER_S2})")
    p.add_argument("--kp-per-hz", type=float, default=KP_PER_S_PER_HZ,
                   help="kp at most this times the estimated lowest natural frequency, 1/(s·Hz), as the controller "
                        f"schedules it (default {KP_PER_S_PER_HZ}; inf: fixed gains)")
    p.add_argument("--no-damping", action="store_true", help="damping units off (the valves' factory default)")
    p.add_argument("--plot", type=Path, metavar="PNG", help="write the Kharitonov roots of every point")
    p.add_argument("--json", action="store_true", help="print every point as JSON")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from cranehil.gateway.gain_schedule import DampingSchedule
    from cranehil.model.crane import load_crane
    from cranehil.progress import progress
    from cranehil.tools.coupled_model import Gains
    from cranehil.tools.stability import check_envelope
    if not 0.0 <= args.estimation_error < 1.0:
        raise SystemExit(f"cranehil stability: --estimation-error must be in [0, 1), not {args.estimation_error}")
    check_output("--plot", args.plot)
    crane = load_crane(args.crane)
    schedule = None if args.no_damping else DampingSchedule(crane.joint("shoulder").rated_flow_m3s)
    gains = Gains(args.kp, args.ki, schedule, args.kp_per_hz)
    envelope, points = grid_of(args, ENVELOPE)
    with progress(2 * points, "point", "stability", disable=args.json) as bar:
        try:
            rows = check_envelope(crane, gains, envelope, args.estimation_error, progress=bar.update)
        except ValueError as exc:
            raise SystemExit(f"cranehil stability: {exc}") from None
    if args.json:
        emit_json([_record(r) for r in rows])
    else:
        _print(rows, args.estimation_error)
    if args.plot:
        _plot(rows, args.plot)
    return 1 if any(r.corner_unstable for r in rows) else 0


def _record(r: Checked) -> dict:
    return {"shoulder_deg": r.shoulder_deg, "elbow_deg": r.elbow_deg, "extension_m": r.extension_m,
            "load_kg": r.load_kg, "raising": r.raising, "nominal_degree": r.nominal_degree,
            "corner_degree": r.corner_degree, "worst_corner": list(r.worst_corner),
            "kharitonov_degree": r.kharitonov_degree, "robust": r.robust, "corner_unstable": r.corner_unstable}


def _where(r: Checked) -> str:
    return (f"shoulder {r.shoulder_deg:.0f}°, elbow {r.elbow_deg:.0f}°, {r.extension_m:.1f} m, {r.load_kg:.0f} kg, "
            f"{'raising' if r.raising else 'lowering'}")


def _print(rows: list[Checked], estimation_error: float) -> None:
    print(f"estimates within ±{100 * estimation_error:.0f} %; stability degree = largest real part of a root (1/s)")
    print(f"{'direction':>9s} {'points':>6s} {'nominal':>8s} {'corners':>8s} {'robust':>7s} {'worst K':>8s}")
    for raising in (True, False):
        part = [r for r in rows if r.raising == raising]
        print(f"{'raising' if raising else 'lowering':>9s} {len(part):6d} "
              f"{sum(r.nominal_degree < 0 for r in part):8d} {sum(not r.corner_unstable for r in part):8d} "
              f"{sum(r.robust for r in part):7d} {max(r.kharitonov_degree for r in part):+8.3f}")
    worst = max(rows, key=lambda r: r.kharitonov_degree)
    print(f"worst Kharitonov margin {-worst.kharitonov_degree:+.3f} 1/s at {_where(worst)}")
    unstable = sorted((r for r in rows if r.corner_unstable), key=lambda r: -r.corner_degree)
    if not unstable:
        print("no corner of the error box is unstable anywhere in the envelope")
        return
    print(f"{len(unstable)} points with an unstable corner (nominal degree, corner degree, "
          "corner K_f/K̂_f sh, el, K_g/K̂_g sh, el, f̂/f):")
    for r in unstable:
        corner = ", ".join(f"{v:.2f}" for v in r.worst_corner)
        print(f"  {_where(r)}: {r.nominal_degree:+.3f}, {r.corner_degree:+.3f} at ({corner})")


def _plot(rows: list[Checked], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(7, 5))
    for raising, colour in ((True, "tab:blue"), (False, "tab:orange")):
        roots = np.concatenate([r.kharitonov_roots for r in rows if r.raising == raising])
        ax.scatter(roots.real, roots.imag, s=4, c=colour, label="raising" if raising else "lowering")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set(xlabel="real part (1/s)", ylabel="imaginary part (rad/s)", xlim=(-20, 5), ylim=(-60, 60),
           title="Roots of the four Kharitonov polynomials over the envelope")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
