"""Independent expected values for the four blocks, written from the paper (Section 3 and 5,
/work/shared/paper NOTES) and docs/conventions.md, without importing ``spacerobot``.

The tests compare the FMUs (and their committed cross-check references) with these, so that a
regenerated snapshot cannot hide a bug: each function here is a second formulation, not a call
into the code under test.

* ``quintic``: the textbook rest-to-rest quintic q0 + (qf - q0) p(tau), p = 10 tau^3 - 15 tau^4
  + 6 tau^5, with its derivatives taken by ``numpy.polynomial`` (not typed in), held outside
  [t0, tf];
* ``paper_disturbance``: Section 5's sinusoids typed in as printed, with Eq. 19's sign (the
  disturbance sits on the left-hand side, so the wrench on the robot is -tau_d);
* ``sinusoid``: the Disturbance FMU's documented parametrisation gain * A sin(omega t + phase);
* ``fuzzy``: the zero-order Sugeno map of Section 3.2 by rule evaluation (triangles with
  shoulder sets, weighted average), as loops over the rules;
* ``control_law``: Eq. 20-26 (cleaned, docs/conventions.md) with H and C qd of the
  controller's model from the Lagrangian oracle, turned into physical actuation by the oracle.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import Polynomial

from . import lagrangian_oracle as oracle

DEG = math.pi / 180.0
#: Section 5 of the paper, in the order x, y, z, phi, theta, psi, th1, th2, th3 (m, rad).
PAPER_START = np.array([0.11, 0.2, -0.3, 5 * DEG, 20 * DEG, 10 * DEG, 10 * DEG, 10 * DEG, 10 * DEG])
PAPER_END = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 40 * DEG, 60 * DEG, -30 * DEG])
PAPER_T0, PAPER_TF = 0.0, 20.0
#: Section 5 gains (times I9): Kp, Ki, Ks, G.
PAPER_GAINS = {"Kp": 3.0, "Ki": 1.5, "Ks": 2.0, "G": 0.1}
#: Section 3.2 fuzzy map: input range, triangle half-width, output range, 7 sets.
PAPER_FUZZY = {"input_range": 5.0, "width": 5.0 / 3.0, "output_range": 5.0}

_SHAPE = Polynomial([0, 0, 0, 10, -15, 6])     # p(tau), p(0) = 0, p(1) = 1, p', p'' = 0 at ends


def quintic(t: float, q0, qf, t0: float = PAPER_T0, tf: float = PAPER_TF):
    """(q, qd, qdd) of the rest-to-rest quintic at time t (s); q0 held before t0, qf after tf."""
    q0, qf = np.asarray(q0, dtype=float), np.asarray(qf, dtype=float)
    span = tf - t0
    if t <= t0:
        return q0.copy(), np.zeros_like(q0), np.zeros_like(q0)
    if t >= tf:
        return qf.copy(), np.zeros_like(q0), np.zeros_like(q0)
    tau = (t - t0) / span
    delta = qf - q0
    return (q0 + delta * _SHAPE(tau), delta * _SHAPE.deriv(1)(tau) / span,
            delta * _SHAPE.deriv(2)(tau) / span**2)


def paper_disturbance(t: float) -> np.ndarray:
    """The wrench on the robot of Section 5's disturbance at time t (s), channel order
    force x y z (N, inertial), torque x y z (N m, body), joint torques 1-3 (N m): -tau_d (Eq. 19
    puts tau_d on the left-hand side: H qdd + C qd + tau_d = tau)."""
    tau_d = np.array([
        0.1 * math.sin(0.3 * t), 0.01 * math.cos(0.1 * t), 0.02 * math.sin(0.3 * t),  # f_b
        0.4 * math.sin(0.3 * t), 0.3 * math.cos(0.1 * t), 0.2 * math.sin(0.3 * t),     # tau_db
        0.1 * math.sin(1.2 * t), 0.108 * math.sin(0.1 * t), -0.1 * math.sin(0.6 * t),  # joints
    ])
    return -tau_d


def sinusoid(t: float, amplitude, omega, phase, gain: float = -1.0, enabled: bool = True):
    """The Disturbance FMU's parametrisation: gain * A sin(omega t + phase), 0 if disabled."""
    if not enabled:
        return np.zeros(len(amplitude))
    return np.array([gain * a * math.sin(w * t + p) for a, w, p in zip(amplitude, omega, phase)])


def fuzzy(s: float, input_range: float = 5.0, width: float = 5.0 / 3.0,
          output_range: float = 5.0, n_sets: int = 7) -> float:
    """Zero-order Sugeno output for one input s: n triangular sets of half-base ``width`` at
    evenly spaced centres on [-input_range, input_range], the two outer ones shoulders
    (membership 1 beyond their centre); rule k maps set k to the singleton k (evenly spaced on
    [-output_range, output_range]); defuzzified by the weighted average."""
    num = den = 0.0
    for k in range(n_sets):
        centre = -input_range + 2 * input_range * k / (n_sets - 1)
        singleton = -output_range + 2 * output_range * k / (n_sets - 1)
        if (k == 0 and s <= centre) or (k == n_sets - 1 and s >= centre):
            mu = 1.0
        else:
            mu = max(0.0, 1.0 - abs(s - centre) / width)
        num += mu * singleton
        den += mu
    return num / den


def control_law(model, q, qd, q_des, qd_des, qdd_des, e_int, mode: str = "FSMC",
                gains: dict | None = None, fuzzy_params: dict | None = None):
    """(u, s): the physical actuation and sliding surfaces of Eq. 20-26 (cleaned):

        e = q_des - q, s = e' + Kp e + Ki int(e),
        Q = H(q) (qdd_des + Kp e' + Ki e + Ks s + G f(s)) + C(q, qd) qd,

    f = sgn (SMC, sgn 0 = 0) or the fuzzy map (FSMC), H and C qd of ``model`` (anything
    ``lagrangian_oracle.as_robot`` accepts) from the oracle; ``gains`` maps "Kp", "Ki", "Ks",
    "G" to a scalar or a 9-vector (default Section 5)."""
    g = {k: np.broadcast_to(np.asarray(v, dtype=float), (9,))
         for k, v in {**PAPER_GAINS, **(gains or {})}.items()}
    fp = {**PAPER_FUZZY, **(fuzzy_params or {})}
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    e, e_dot = np.asarray(q_des) - q, np.asarray(qd_des) - qd
    s = e_dot + g["Kp"] * e + g["Ki"] * np.asarray(e_int)
    if mode == "SMC":
        f = np.array([float(si > 0) - float(si < 0) for si in s])
    elif mode == "FSMC":
        f = np.array([fuzzy(si, **fp) for si in s])
    else:
        raise ValueError(f"mode = {mode!r}: FSMC or SMC")
    qdd_cmd = np.asarray(qdd_des) + g["Kp"] * e_dot + g["Ki"] * e + g["Ks"] * s + g["G"] * f
    force = oracle.inverse_dynamics(model, q, qd, qdd_cmd)
    return oracle.actuation(model, q, force), s
