"""Redundancy resolution (Münzer ch. 6): five ways to turn the tool-centre velocity into three joint rates.

All of them satisfy J·q̇ = v exactly (the tool centre goes where asked); they
differ in what they do with the one spare degree of freedom:

- elbow + extension (the thesis's default): the shoulder stays locked, and
  moves only when the elbow or the extension would run into a limit; then the
  minimum-norm solution with joint-limit avoidance is blended in over the
  limit margin;
- manual shoulder: the operator's thumbwheel drives the shoulder, elbow and
  extension cancel its tool-centre motion (eq. 6.14-6.15);
- minimum norm in joint space or in actuator (cylinder) space, with gradient
  projection of the joint-limit objective H = Σ cosh(γ (θ − θ_c)/(θ_max − θ_min))
  into the null space, q̇ = J⁺v + k (I − J⁺J) ∇H (γ = 15 and 10 as in the
  thesis; the thesis's k values mix signs between its tables, here every k is
  negative, so the projection always lowers H, away from the limits);
- minimum force: the projection of a joint-limit term plus a cylinder-force
  term Σ cosh(γ_F F/F_max), the static cylinder forces F(q) coming from the
  controller's model of the crane (γ_L = 10, γ_F = 50).

A crane without a telescope (extension locked) has no spare degree of
freedom: `two_link` solves the shoulder and elbow rates directly.

Near a singular configuration the pseudo-inverse is damped (least squares with
a damping that grows as the smallest singular value falls), so rates stay bounded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranehil.dbc.vocabulary import Strategy
from cranehil.model.kinematics import jacobian

USES_CYLINDER_GAINS = (Strategy.MinNormActuator,)   # the strategies that need `resolve`'s gains
SINGULAR_SIGMA = 0.05  # below this smallest singular value the pseudo-inverse is damped
MIN_EXTENSION_M = 0.5  # the elbow-extension pair is singular at zero extension (det = −L2)
MAX_NULL_RATE = 0.1    # the self-motion that avoids limits never exceeds this (rad/s or m/s, as a vector)


@dataclass(frozen=True)
class Limits:
    lo: np.ndarray   # shoulder, elbow, extension (rad, rad, m)
    hi: np.ndarray
    margin: np.ndarray

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)


def damped_pinv(j: np.ndarray) -> np.ndarray:
    """J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ for a 2-row J, λ = 0 away from singularities."""
    (a, b), (_, c) = j @ j.T
    # the smaller singular value of J: the root of the smaller eigenvalue of the symmetric 2×2 J Jᵀ
    sigma_min = math.sqrt(max(0.5 * (a + c) - math.hypot(0.5 * (a - c), b), 0.0))
    lam = 0.0 if sigma_min >= SINGULAR_SIGMA else SINGULAR_SIGMA * (1.0 - sigma_min / SINGULAR_SIGMA)
    a, c = a + lam * lam, c + lam * lam
    det = a * c - b * b
    return j.T @ (np.array([[c, -b], [-b, a]]) / det)


def limit_gradient(q: np.ndarray, limits: Limits, gamma: float) -> np.ndarray:
    """∇H of H = Σ cosh(γ (q − q_c)/(q_max − q_min)): points away from the middle of the range."""
    span = limits.hi - limits.lo
    x = np.clip((q - limits.centre) / span, -0.5, 0.5)  # beyond a limit, push as hard as at the limit
    return gamma / span * np.sinh(gamma * x)


def projected(j: np.ndarray, v: np.ndarray, gradient: np.ndarray, k: float) -> np.ndarray:
    """J⁺v plus the null-space motion k (I − J⁺J) ∇H, the latter capped at MAX_NULL_RATE."""
    jp = damped_pinv(j)
    null = k * (np.eye(j.shape[1]) - jp @ j) @ gradient
    size = float(np.linalg.norm(null))
    if size > MAX_NULL_RATE:
        null *= MAX_NULL_RATE / size
    return jp @ v + null


def elbow_extension(j: np.ndarray, q: np.ndarray, v: np.ndarray, limits: Limits) -> np.ndarray:
    """Shoulder locked; inside a joint's limit margin, moving towards the limit, the minimum-norm solution with
    limit avoidance (the shoulder helps) is blended in, fully at the limit. Both solve J·q̇ = v, so the blend does
    too, and the hand-over is smooth instead of switching back and forth at the margin's edge."""
    def helped() -> np.ndarray:
        return projected(j, v, limit_gradient(q, limits, 15.0), -0.05)

    if q[2] < MIN_EXTENSION_M:
        return helped()
    (_, a, b), (_, c, d) = j   # elbow and extension columns: det = -L2, regular above MIN_EXTENSION_M
    det = a * d - b * c
    rates = np.array([0.0, (d * v[0] - b * v[1]) / det, (a * v[1] - c * v[0]) / det])
    depth = 0.0
    for i in (1, 2):
        if rates[i] < 0:
            depth = max(depth, (limits.lo[i] + limits.margin[i] - q[i]) / limits.margin[i])
        elif rates[i] > 0:
            depth = max(depth, (q[i] - limits.hi[i] + limits.margin[i]) / limits.margin[i])
    w = min(max(depth, 0.0), 1.0)
    return rates if w == 0.0 else (1.0 - w) * rates + w * helped()


def manual_shoulder(j: np.ndarray, v: np.ndarray, shoulder_rate: float) -> np.ndarray:
    """Eq. 6.14-6.15: elbow and extension make v with the shoulder moving at the operator's rate."""
    sub = j[:, 1:]
    rest = damped_pinv(sub) @ (v - j[:, 0] * shoulder_rate)
    return np.concatenate([[shoulder_rate], rest])


def actuator_space(j: np.ndarray, gains: np.ndarray, v: np.ndarray, gradient_cyl: np.ndarray, k: float) -> np.ndarray:
    """Minimum norm of cylinder speeds: J_a = J·diag(1/K_g); returns joint rates."""
    ja = j / gains  # dθ/dL = 1/K_g per column
    cyl = projected(ja, v, gradient_cyl, k)
    return cyl / gains


def force_gradient(q: np.ndarray, forces, force_max: float, gamma: float = 50.0, h: float = 1e-4) -> np.ndarray:
    """∇_q Σ cosh(γ F_i(q)/F_max) by central differences of the static force model `forces(q)`."""
    def objective(x: np.ndarray) -> float:
        return float(np.sum(np.cosh(gamma * np.asarray(forces(x)) / force_max)))

    grad = np.zeros(3)
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = h
        grad[i] = (objective(q + dq) - objective(q - dq)) / (2 * h)
    return grad


def two_link(l1_m: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Shoulder and elbow rates for v with the extension locked (rate 0); damped near the stretched-out arm."""
    j = jacobian(l1_m, q[0], q[1], q[2])[:, :2]
    return np.concatenate([damped_pinv(j) @ v, [0.0]])


def resolve(strategy: int, l1_m: float, q: np.ndarray, v: np.ndarray, limits: Limits, *,
            shoulder_rate: float = 0.0, gains: np.ndarray | None = None,
            forces=None, force_max: float = 1.0) -> np.ndarray:
    """Joint rates (α̇, β̇, L̇2) for the tool-centre velocity v with the chosen `Strategy`."""
    j = jacobian(l1_m, q[0], q[1], q[2])
    if strategy == Strategy.ElbowExtension:
        return elbow_extension(j, q, v, limits)
    if strategy == Strategy.ManualShoulder:
        return manual_shoulder(j, v, shoulder_rate)
    if strategy == Strategy.MinNormJoint:
        return projected(j, v, limit_gradient(q, limits, 15.0), -5e-4)
    if strategy == Strategy.MinNormActuator:
        gains = np.ones(3) if gains is None else gains
        return actuator_space(j, gains, v, limit_gradient(q, limits, 10.0) / gains, -0.005)
    if strategy == Strategy.MinForce:
        if forces is None:
            raise ValueError("the minimum-force strategy needs a static force model")
        grad = 1e-3 * limit_gradient(q, limits, 10.0) + 5e-3 * force_gradient(q, forces, force_max) / 50.0
        return projected(j, v, grad, -1.0)
    raise ValueError(f"unknown redundancy strategy {strategy}")


