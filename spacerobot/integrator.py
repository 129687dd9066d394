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


def plant_rhs(t: float, x: np.ndarray, u: np.ndarray, dyn: RobotDynamics) -> np.ndarray:
    """dx/dt = [qd, qdd] of the free-flying robot under physical actuation u (see dynamics)."""
    n = dyn.nq
    q, qd = x[:n], x[n:]
    dx = np.empty(2 * n)
    dx[:n] = qd
    dx[n:] = dyn.forward_dynamics(q, qd, generalized_force(q, u))
    return dx


def rk4_step(f, t: float, x: np.ndarray, u, h: float, params) -> np.ndarray:
    """One classical RK4 step of size h (s) from (t, x) with input u held."""
    half = 0.5 * h
    k1 = f(t, x, u, params)
    k2 = f(t + half, x + half * k1, u, params)
    k3 = f(t + half, x + half * k2, u, params)
    k4 = f(t + h, x + h * k3, u, params)
    k2 += k3
    k2 *= 2.0
    k2 += k1
    k2 += k4
    k2 *= h / 6.0
    return x + k2


def substeps(step: float, max_step: float) -> int:
    """Number of equal internal steps no longer than max_step that cover ``step``."""
    return max(1, math.ceil(step / max_step - 1e-9))


def integrate(f, t: float, x: np.ndarray, u, step: float, max_step: float, params) -> np.ndarray:
    """Integrate over one communication step with equal RK4 substeps <= max_step (s)."""
    n = substeps(step, max_step)
    h = step / n
    for k in range(n):
        x = rk4_step(f, t + k * h, x, u, h, params)
    return x


def check_state(x: np.ndarray, t: float, previous: np.ndarray | None = None) -> None:
    """Raise SimulationError if x is not finite or the pitch is at (or, since ``previous``,
    crossed) the Euler singularity theta = +-pi/2."""
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x))[0])
        raise SimulationError(f"state x[{bad}] = {float(x[bad])!r} is not finite at t = {t:.17g} s")
    crossed = previous is not None and math.cos(x[4]) * math.cos(previous[4]) <= 0.0
    if crossed or abs(math.cos(x[4])) < SINGULARITY_COS:
        raise SimulationError(
            f"pitch theta = {float(x[4])!r} rad at t = {t:.17g} s is at the Euler-angle singularity "
            "(|cos theta| < 1e-6 or crossed): the body-rate map of Eq. 2 is not invertible")
