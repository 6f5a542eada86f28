"""Flow sharing (Münzer app. E): one factor scales every joint so the tool centre keeps its direction.

Each joint's flow demand is its cylinder speed times the area that takes the
pump's oil in that direction (piston side extending, rod side retracting; the
rod side only for a regenerative extend). When the sum exceeds the pump, or one
demand exceeds its valve section, all demands are scaled by the same
K = min(1, (q_pump − Σ fb_i) / Σ|q_i|, min_i q_rated,i / |q_i|). Scaling every joint rate
by one factor scales the tool-centre velocity and keeps its direction. The
limits are applied with a headroom (90 %), and the oil the joint loops'
feedback adds, fb_i = max(|q_i + f_i| − |q_i|, 0) for feedback flow f_i (a
joint that lags its reference: a cylinder still building pressure, a valve
that gives less than its characteristic says; a joint running ahead adds
none), is served first: the
feed-forward shares what the pump has left, so a lagging joint catches up
while the others wait for it, and the pump's own saturation (where the least
loaded section takes the oil) never decides who slows.
"""

from __future__ import annotations

HEADROOM = 0.9


def sharing_factor(demands_m3s: dict[str, float], rated_m3s: dict[str, float], pump_m3s: float,
                   feedback_m3s: dict[str, float] | None = None, headroom: float = HEADROOM) -> float:
    """The common scale factor K in [0, 1] for the given signed feed-forward flow demands, with the joint loops'
    feedback flows (signed) taken from the pump first."""
    feedback = feedback_m3s or {}
    extra = sum(max(abs(q + feedback.get(j, 0.0)) - abs(q), 0.0) for j, q in demands_m3s.items())
    left = headroom * pump_m3s - extra
    total = sum(abs(q) for q in demands_m3s.values())
    k = 1.0 if total <= left or total == 0.0 else max(left, 0.0) / total
    for joint, q in demands_m3s.items():
        if abs(q) > headroom * rated_m3s[joint]:
            k = min(k, headroom * rated_m3s[joint] / abs(q))
    return k
