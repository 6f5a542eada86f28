"""The fitted crane file: the data sheet's own file with what the fit identified written in, its comments
kept (tomlkit), each fitted value marked with its uncertainty and each value the log could not show marked
as the data sheet's. A header names the log and gives the fit's residuals; the payload the log carried is
in the header too (it is the run's, not the crane's)."""

from __future__ import annotations

import hashlib
import math

import tomlkit

from cranehil.model.units import LPM

from .estimate import Estimate
from .fit import CraneFit


def _sig(value: float, digits: int = 5) -> float:
    return float(f"{value:.{digits}g}")


def _mark(item, estimate: Estimate, unit_note: str = "") -> None:
    if estimate.identified:
        item.comment(f"fitted: {unit_note}±{estimate.sigma:.2g} ({estimate.note})" if math.isfinite(estimate.sigma)
                     else f"fitted ({estimate.note})")
    else:
        item.comment(f"not identified, the data sheet's: {estimate.note}")


def _scale(table, key: str, estimate: Estimate) -> None:
    """table[key] times the estimate's scale (kept as it is where not identified)."""
    if estimate.identified:
        value = table[key]
        table[key] = ([_sig(float(v) * estimate.value) for v in value] if isinstance(value, list)
                      else _sig(float(value) * estimate.value))
    _mark(table[key], estimate, f"x{estimate.value:.4g} ")


def fitted_crane_text(fit: CraneFit) -> str:
    doc = tomlkit.parse(fit.crane.text)
    doc["name"] = f"{fit.crane.name}-fitted"
    for joint, dirs in fit.valves.items():
        valve = doc["joints"][joint]["valve"]
        for direction, d in dirs.items():
            valve[f"deadband_{direction}"] = _sig(d.deadband.value, 4)
            _mark(valve[f"deadband_{direction}"], d.deadband)
            _scale(valve, f"flow_{direction}", d.flow_scale)
    pump = fit.pump_flow_m3s
    if pump.identified:
        doc["pump"]["flow_lpm"] = _sig(pump.value / LPM, 4)
    _mark(doc["pump"]["flow_lpm"], Estimate(pump.value / LPM, pump.sigma / LPM, pump.identified, "L/min",
                                            pump.note))
    mech, hyd, s = doc["mechanics"], doc["hydraulics"], fit.statics
    for key in ("shoulder_mass_kg", "extension_mass_kg", "extension_moving_mass_kg"):
        _scale(mech, key, s.mass_scale)
    for key in ("youngs_modulus_gpa", "extension_ei_n_m2"):
        _scale(mech, key, fit.springs.beams)
    _scale(hyd, "bulk_modulus_bar", fit.springs.oil)
    _scale(mech, "strain_per_torque_um_m_per_kn_m", s.strain_factor)
    for key in ("viscous_n_per_m_s", "coulomb_n"):
        _scale(hyd, key, fit.friction)
    return _header(fit) + tomlkit.dumps(doc)


def _header(fit: CraneFit) -> str:
    with fit.log.open("rb") as f:
        digest = hashlib.file_digest(f, "sha256").hexdigest()[:16]
    lines = [f"# Fitted by `cranehil fit` to {fit.log.name} (sha256 {digest}..., {fit.duration_s:.0f} s of the machine "
             "bus),",
             f"# from the data sheet {fit.crane.file_name}. The log carried a payload of "
             f"{round(fit.statics.payload_kg.value) + 0:d} ± {fit.statics.payload_kg.sigma:.0f} kg"
             if fit.statics.payload_kg.identified else "# The payload could not be identified.",
             "# Residuals of the valves' flow fits (RMS, L/min):"]
    for joint, dirs in fit.valves.items():
        parts = [f"{d} {f.residual_rms_m3s / LPM:.3f} ({f.points} holds)" for d, f in dirs.items()
                 if math.isfinite(f.residual_rms_m3s)]
        lines.append(f"#   {joint}: {', '.join(parts) or 'not fitted'}")
    return "\n".join(lines) + "\n"
