"""Sliding-mode (SMC) and fuzzy sliding-mode (FSMC) tracking law of Section 3.

    e = q_des - q,  s = e_dot + Kp e + Ki int(e) dt                         (Eq. 20-22)
    Q = H(q) (qdd_des + Kp e_dot + Ki e + Ks s + G f(s)) + C(q, qd) qd     (Eq. 24-26)

with f = sgn (SMC) or the fuzzy map (FSMC). The printed Eq. 26 adds tau_d and du a second time;
the controller cannot know tau_d, so they are left out. H and C are the controller's own nominal
model (a ``RobotDynamics`` of its own description), evaluated in one recursive Newton-Euler pass.
The output is the physical actuation u (base force inertial, base torque body, joint torques),
see ``spacerobot.dynamics``. The integral of e is advanced by the caller (``integrate_error``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .dynamics import RobotDynamics, actuation
from .fuzzy import FuzzyMap

MODES = ("FSMC", "SMC")


@dataclass(frozen=True)
class Gains:
    """Diagonals of Kp, Ki, Ks, G (Section 5: 3, 1.5, 2, 0.1 times I9). Units 1/s, 1/s^2, 1/s, 1/s^2."""

    kp: np.ndarray = field(default_factory=lambda: np.full(9, 3.0))
    ki: np.ndarray = field(default_factory=lambda: np.full(9, 1.5))
    ks: np.ndarray = field(default_factory=lambda: np.full(9, 2.0))
    g: np.ndarray = field(default_factory=lambda: np.full(9, 0.1))

    def validate(self) -> None:
        """Raise ValueError unless every gain is finite and >= 0 (Kp, Ki, Ks > 0)."""
        for name in ("kp", "ki", "ks", "g"):
            values = np.asarray(getattr(self, name), dtype=float)
            bad = ~np.isfinite(values) | (values < 0) | ((values == 0) & (name != "g"))
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                rule = ">= 0" if name == "g" else "> 0"
                raise ValueError(f"{name}[{i}] = {float(values[i])!r}: gain must be finite and {rule}")


def sliding_surface(e, e_dot, e_int, gains: Gains) -> np.ndarray:
    """s = e_dot + Kp e + Ki int(e) (Eq. 20), elementwise (units of qd)."""
    return e_dot + gains.kp * e + gains.ki * e_int


def switching_term(s, mode: str, fuzzy: FuzzyMap) -> np.ndarray:
    """f(s): sgn(s) for SMC (sgn(0) = 0), the fuzzy map for FSMC."""
    if mode == "SMC":
        return np.sign(s)
    if mode == "FSMC":
        return fuzzy(s)
    raise ValueError(f"mode = {mode!r}: must be one of {MODES}")


def integrate_error(e_int, e, h: float) -> np.ndarray:
    """Advance int(e) over one communication step of h seconds, e held (forward Euler)."""
    return e_int + h * e


@dataclass
class SlidingModeController:
    """The tracking law with its nominal model. Call ``output`` at each communication point."""

    model: RobotDynamics
    gains: Gains = field(default_factory=Gains)
    mode: str = "FSMC"
    fuzzy: FuzzyMap = field(default_factory=FuzzyMap)

    def __post_init__(self):
        self.gains.validate()
        switching_term(np.zeros(1), self.mode, self.fuzzy)

    def generalized_force(self, q, qd, q_des, qd_des, qdd_des, e_int):
        """Return (Q, s): the commanded generalized force and the sliding surfaces."""
        e, e_dot = q_des - q, qd_des - qd
        s = sliding_surface(e, e_dot, e_int, self.gains)
        g = self.gains
        qdd_cmd = (qdd_des + g.kp * e_dot + g.ki * e + g.ks * s
                   + g.g * switching_term(s, self.mode, self.fuzzy))
        return self.model.inverse_dynamics(q, qd, qdd_cmd), s

    def output(self, q, qd, q_des, qd_des, qdd_des, e_int):
        """Return (u, s): physical actuation (9) and sliding surfaces (9)."""
        force, s = self.generalized_force(q, qd, q_des, qd_des, qdd_des, e_int)
        return actuation(q, force), s
