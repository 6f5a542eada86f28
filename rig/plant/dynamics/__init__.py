"""The crane plant's equations, compiled with numba: state in, next state out.

Coordinates: shoulder link angle α and elbow link angle β (rad, the beams'
real angles, deflection included), extension L2 (m), slew ψ (rad); per
actuator (slew, shoulder, elbow, extension) the two chamber pressures (Pa) and
the spool position and velocity (fraction of stroke). The cylinder acts on its
beam through the beam's lumped torsion spring (Münzer §2.3): with a massless
cylinder side, the transmitted torque F·K_g equals the spring torque, so the
cylinder-side joint angle θ_c = θ + F·K_g/K_s follows algebraically and the
cylinder speed from differentiating that balance; the joint sensors see θ_c,
the tool centre follows θ. The 2×2 mass matrix is that of eq. 2.13-2.15
(rods L1, L2, point load); Coriolis and centrifugal terms are left out (joint
rates stay below ~0.2 rad/s, where they are under 1 % of gravity). The
extension is a rigid prismatic joint carrying its moving sections and the load.

The beams' centres of mass sit at fractions c1, c2 of their lengths (½ for
Münzer's rods). The payload is either rigid at the tool centre or hangs on an
elastic rope (a pendulum in the crane's plane; the rope goes slack under
compression), its tension fed back to the joints through the Jacobian. A
locked joint (slew or extension) keeps its start position.

Valves: spool as a critically damped 2nd-order element with a rate limit and
an overlap (dead-band); pressure-compensated meter-in through the flow
characteristic, meter-out through an orifice sized for the rated flow, the
end cushions throttling the outlet over the last few centimetres of stroke, the
over-centre valve in series on the load side when lowering (opened by its own
pressure plus the pilot ratio times the rod-side pressure), regeneration when
extending the telescope, through a second holding valve on the rod side (the
two-direction one) where the telescope has over-centre valves. Or an
uncompensated 4/3 orifice valve (Villa Escusol's). Supply: a fixed pump with
load-sensing regulation; when the demand exceeds the pump, the pump pressure
sags until the compensated flows add up to the pump flow, so the most loaded
section loses its flow first. Or a constant-pressure source.

Scheme: fixed-step semi-implicit Euler at `dt` (0.2 ms by default). The
stiffest parts are the orifices' laminar region around zero pressure drop and
the oil springs of nearly empty chambers (time constants ≥ ~1 ms with the
default volumes); 0.2 ms keeps every mode inside the stability region (results
agree with 0.1 ms steps to ~1e-3), and at ~0.5 µs per compiled step, 50 steps
per 10 ms rig tick run far faster than real time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cranehil.model import cylinder
from cranehil.runtime.jit import compiled_together, njit

from .compiled import kernel
from .cylinders import boom_cylinder
from .layout import *  # noqa: F403 - the arrays' layout is the package's vocabulary: dynamics.Q_PUMP
from .layout import (
    ALPHA,
    ALPHA_D,
    BETA,
    BETA_D,
    E_ACTUATORS,
    E_LOAD_SENSING,
    E_PUMP,
    EI_EXT,
    EXT,
    EXT_D,
    K_SHOULDER,
    N_STATE,
    N_WORK,
    PAY_VX,
    PAY_VY,
    PAY_X,
    PAY_Y,
    PRESSURE,
    Q_PUMP,
    RATE,
    RELIEF,
    SLEW,
    SLEW_D,
    SPOOL,
    SPOOL_D,
    SUPPLY_P,
)
from .mechanics import extension_rates, lever_arms, link_rates, mass_matrix, rope_forces, slew_rates, spool_rates
from .valves import valve_flows

# its kernels call each other across its modules, and the model's quadrangle: cached as one (before any compiles)
compiled_together(Path(__file__).parent, depends_on=[Path(cylinder.__file__)], what="the plant's kernels")


@kernel
def derivatives(x, sc, geo, hyd, flow, lim, u, dx, aux, work):
    """The state's rates into `dx` (cleared by the caller) and the auxiliary outputs into `aux`; `work`
    (N_WORK × 4) is scratch that carries the cylinders' lengths from one step to the next."""
    p_pump, q_in_total = valve_flows(x, sc, hyd, flow, aux, work)
    arm = lever_arms(x, sc)
    mass = mass_matrix(sc, x[EXT], x[BETA])
    f_x, f_y = rope_forces(x, sc, arm, dx)
    tau_a = boom_cylinder(x, sc, geo, hyd, lim, work, 1, sc[K_SHOULDER], mass[0], dx, aux)
    tau_b = boom_cylinder(x, sc, geo, hyd, lim, work, 2, 3.0 * sc[EI_EXT] / x[EXT], mass[2], dx, aux)
    link_rates(x, sc, arm, mass, tau_a, tau_b, f_x, f_y, dx)
    extension_rates(x, sc, hyd, lim, work, arm, f_x, f_y, dx)
    slew_rates(x, sc, geo, hyd, lim, work, arm, dx)
    spool_rates(x, sc, u, dx)
    dx[E_PUMP] = p_pump * (q_in_total if sc[SUPPLY_P] > 0.0 else sc[Q_PUMP])
    dx[E_LOAD_SENSING] = p_pump * q_in_total


@njit(cache=True)
def advance(x, sc, geo, hyd, flow, lim, u, dt, steps, aux):
    """Integrate `steps` fixed steps of `dt` in place (semi-implicit Euler: rates first, then positions)."""
    dx = np.zeros(N_STATE)
    work = np.zeros((N_WORK, 4))
    for _ in range(steps):
        dx[:] = 0.0
        derivatives(x, sc, geo, hyd, flow, lim, u, dx, aux, work)
        for i in (ALPHA_D, BETA_D, EXT_D, SLEW_D, PAY_VX, PAY_VY):
            x[i] += dx[i] * dt
        x[ALPHA] += x[ALPHA_D] * dt
        x[BETA] += x[BETA_D] * dt
        x[EXT] += x[EXT_D] * dt
        x[SLEW] += x[SLEW_D] * dt
        x[PAY_X] += x[PAY_VX] * dt
        x[PAY_Y] += x[PAY_VY] * dt
        for i in range(PRESSURE, PRESSURE + 8):
            x[i] = min(max(x[i] + dx[i] * dt, 0.0), 1.2 * sc[RELIEF])
        for j in range(4):
            v = x[SPOOL_D + j] + dx[SPOOL_D + j] * dt
            v = min(max(v, -sc[RATE]), sc[RATE])
            x[SPOOL_D + j] = v
            x[SPOOL + j] = min(max(x[SPOOL + j] + v * dt, -1.0), 1.0)
        x[E_PUMP] += dx[E_PUMP] * dt
        x[E_ACTUATORS] += dx[E_ACTUATORS] * dt
        x[E_LOAD_SENSING] += dx[E_LOAD_SENSING] * dt
