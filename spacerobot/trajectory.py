"""Quintic point-to-point trajectory (Section 3.3), per coordinate.

    q(t) = a0 + a1 t + a2 t^2 + a3 t^3 + a4 t^4 + a5 t^5,   t0 <= t <= tf

with zero velocity and acceleration at both ends (Eq. 29-30 of the paper are misprinted; this is
the polynomial its coefficient equation defines). Before t0 the start is held, after tf the end.
"""
from __future__ import annotations

import numpy as np


def quintic_coefficients(q0, qf, t0: float, tf: float) -> np.ndarray:
    """Coefficients a0..a5 (rows) of the rest-to-rest quintic from q0 at t0 to qf at tf.

    Solves the 6x6 boundary-condition system printed in Section 3.3; shape (6, len(q0)).
    """
    q0, qf = np.atleast_1d(q0).astype(float), np.atleast_1d(qf).astype(float)

    def rows(t):
        return [[1, t, t**2, t**3, t**4, t**5],
                [0, 1, 2 * t, 3 * t**2, 4 * t**3, 5 * t**4],
                [0, 0, 2, 6 * t, 12 * t**2, 20 * t**3]]

    m = np.array(rows(t0) + rows(tf), dtype=float)
    zeros = np.zeros_like(q0)
    rhs = np.vstack([q0, zeros, zeros, qf, zeros, zeros])
    return np.linalg.solve(m, rhs)


def quintic(t: float, q0, qf, t0: float, tf: float):
    """Desired position, velocity and acceleration at time t (s).

    Uses the normalised form q0 + (qf - q0)(10 tau^3 - 15 tau^4 + 6 tau^5), tau = (t-t0)/(tf-t0),
    which equals the coefficient form exactly and is better conditioned for large t.
    Returns three arrays with the shape of q0 (units of q, q/s, q/s^2).
    """
    q0, qf = np.asarray(q0, dtype=float), np.asarray(qf, dtype=float)
    span = tf - t0
    tau = min(max((t - t0) / span, 0.0), 1.0)
    delta = qf - q0
    shape = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    moving = 0.0 < tau < 1.0
    dshape = 30.0 * tau**2 * (1.0 - tau) ** 2 / span if moving else 0.0
    ddshape = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / span**2 if moving else 0.0
    return q0 + delta * shape, delta * dshape, delta * ddshape
