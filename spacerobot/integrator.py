"""Time integration of the plant between communication points.

Method: classical fourth-order Runge-Kutta with a fixed internal step, the input held constant
over the communication step (zero-order hold of the *physical* actuation: a body-frame torque
stays fixed in the body while the attitude moves). Right-hand sides have the signature
``f(t, x, u, params)`` (python-control's), x = [q, qd].
"""
from __future__ import annotations

import math

import numpy as np

from .dynamics import RobotDynamics, generalized_force


class SimulationError(RuntimeError):
    """The state left the domain where the model is valid (non-finite, Euler singularity)."""


#: |cos(theta)| below this is treated as the pitch singularity of the Euler angles.
SINGULARITY_COS = 1e-6
#: Largest change of any angle (rad) in one internal step that still counts as resolved. RK4's
#: local error grows like (omega h)^5 / 120: 8e-8 at 0.1 rad per step, 2.6e-4 at 0.5 (near the
#: Euler singularity the rates blow up within a few steps). The paper's runs move < 0.002 rad
#: per 1 ms step.
MAX_ANGLE_STEP = 0.1
#: Most internal steps one call may take: bounds the work of one communication step.
MAX_SUBSTEPS = 1_000_000
#: Index of the pitch angle theta in x = [q, qd] (paper order).
THETA = 4


def plant_rhs(t: float, x: np.ndarray, u: np.ndarray, dyn: RobotDynamics) -> np.ndarray:
    """dx/dt = [qd, qdd] of the free-flying robot under physical actuation u (see dynamics)."""
    n = dyn.nq
    q, qd = x[:n], x[n:]
    dx = np.empty(2 * n)
    dx[:n] = qd
    dx[n:] = dyn.forward_dynamics(q, qd, generalized_force(q, u))
    return dx


def rk4_step(f, t: float, x: np.ndarray, u, h: float, params, domain=None) -> np.ndarray:
    """One classical RK4 step of size h (s) from (t, x) with input u held. With a ``domain``
    (``PlantDomain``) every stage state is checked: the step is refused as soon as one leaves
    the model's domain."""
    half = 0.5 * h
    k1 = f(t, x, u, params)
    x2 = x + half * k1
    if domain is not None:
        domain.stage(x2, t + half, 2)
    k2 = f(t + half, x2, u, params)
    x3 = x + half * k2
    if domain is not None:
        domain.stage(x3, t + half, 3)
    k3 = f(t + half, x3, u, params)
    x4 = x + h * k3
    if domain is not None:
        domain.stage(x4, t + h, 4)
    k4 = f(t + h, x4, u, params)
    k2 += k3
    k2 *= 2.0
    k2 += k1
    k2 += k4
    k2 *= h / 6.0
    return x + k2


def substeps(step: float, max_step: float) -> int:
    """Number of equal internal steps no longer than max_step that cover ``step``."""
    return max(1, math.ceil(step / max_step - 1e-9))


def integrate(f, t: float, x: np.ndarray, u, step: float, max_step: float, params,
              domain=None) -> np.ndarray:
    """Integrate over one communication step with equal RK4 substeps <= max_step (s).

    Raises SimulationError if the step needs more than MAX_SUBSTEPS substeps and, with a
    ``domain`` (``PlantDomain``), as soon as a stage or substep state leaves it.
    """
    n = substeps(step, max_step)
    if n > MAX_SUBSTEPS:
        raise SimulationError(f"step {step!r} s with max_step {max_step!r} s needs {n} internal "
                              f"steps (at most {MAX_SUBSTEPS} per call)")
    h = step / n
    for k in range(n):
        previous = x
        x = rk4_step(f, t + k * h, x, u, h, params, domain)
        if domain is not None:
            domain.step(previous, x, t + (k + 1) * h, h)
    return x


class PlantDomain:
    """Where the plant's state x = [q, qd] (paper order) is valid: finite, away from the Euler
    singularity, and resolved by the step (no angle of ``angles``, indices into q, moving more
    than MAX_ANGLE_STEP in one internal step)."""

    def __init__(self, angles):
        self.angles = np.asarray(angles, dtype=np.intp)

    def stage(self, x: np.ndarray, t: float, stage: int) -> None:
        """Raise SimulationError if an RK4 stage state is not finite or at the singularity."""
        if not (math.isfinite(x.sum()) and abs(math.cos(x[THETA])) >= SINGULARITY_COS):
            try:
                check_state(x, t)
            except SimulationError as exc:
                raise SimulationError(f"RK4 stage {stage}: {exc}") from None

    def step(self, previous: np.ndarray, x: np.ndarray, t: float, h: float) -> None:
        """Raise SimulationError if a substep left the domain or did not resolve the motion."""
        check_state(x, t, previous)
        check_resolved(previous, x, self.angles, t, h)


def check_resolved(previous: np.ndarray, x: np.ndarray, angles, t: float, h: float) -> None:
    """Raise SimulationError if an angle moved by more than MAX_ANGLE_STEP in one step h."""
    jump = np.abs(x[angles] - previous[angles])
    worst = int(np.argmax(jump))
    if jump[worst] > MAX_ANGLE_STEP:
        i = int(np.asarray(angles)[worst])
        raise SimulationError(
            f"coordinate q[{i}] moved {float(jump[worst]):.6g} rad in one internal step of "
            f"{h:g} s at t = {t:.17g} s (rate {float(x[len(x) // 2 + i]):.6g} /s): the motion "
            f"is not resolved (limit {MAX_ANGLE_STEP} rad per step; reduce max_step, or the "
            "attitude is near the Euler singularity theta = +-pi/2)")


def check_state(x: np.ndarray, t: float, previous: np.ndarray | None = None) -> None:
    """Raise SimulationError if x is not finite or the pitch is at (or, since ``previous``,
    crossed) the Euler singularity theta = +-pi/2."""
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x))[0])
        raise SimulationError(f"state x[{bad}] = {float(x[bad])!r} is not finite at t = {t:.17g} s")
    crossed = previous is not None and math.cos(x[THETA]) * math.cos(previous[THETA]) <= 0.0
    if crossed or abs(math.cos(x[THETA])) < SINGULARITY_COS:
        raise SimulationError(
            f"pitch theta = {float(x[THETA])!r} rad at t = {t:.17g} s is at the Euler-angle singularity "
            "(|cos theta| < 1e-6 or crossed): the body-rate map of Eq. 2 is not invertible")
