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
    """Diagonals of Kp, Ki, Ks, G (1/s, 1/s^2, 1/s, 1/s^2): one array per gain with one entry per
    coordinate, or a number for every coordinate. Defaults: Section 5's 3, 1.5, 2 and 0.1."""

    kp: np.ndarray | float = 3.0
    ki: np.ndarray | float = 1.5
    ks: np.ndarray | float = 2.0
    g: np.ndarray | float = 0.1

    def resized(self, n: int) -> "Gains":
        """The same gains as arrays of n entries (a number is repeated)."""
        return Gains(*(np.array(np.broadcast_to(np.asarray(getattr(self, k), dtype=float), (n,)))
                       for k in ("kp", "ki", "ks", "g")))

    def validate(self, names: dict[str, list[str]] | None = None) -> None:
        """Raise ValueError unless every gain is finite, Kp > 0, Ki, Ks, G >= 0 and Ks + G > 0.

        Kp > 0 makes the sliding surface s = 0 a stable error dynamics (Ki = 0 is a PD surface);
        Ks + G > 0 is needed for s to be driven to 0 at all. ``names`` (gain -> one name per
        coordinate) names the offending entry; default ``kp[i]``.
        """
        n = max(np.size(getattr(self, k)) for k in ("kp", "ki", "ks", "g"))
        arrays = {k: np.broadcast_to(np.asarray(getattr(self, k), dtype=float), (n,))
                  for k in ("kp", "ki", "ks", "g")}

        def name(key, i):
            return names[key][i] if names else f"{key}[{i}]"

        for key, values in arrays.items():
            for i, v in enumerate(values):
                if not np.isfinite(v):
                    raise ValueError(f"{name(key, i)} = {float(v)!r}: must be a finite number")
                if v < 0 or (v == 0 and key == "kp"):
                    rule = "> 0" if key == "kp" else ">= 0"
                    raise ValueError(f"{name(key, i)} = {float(v)!r}: gain must be finite and "
                                     f"{rule}")
        for i in np.flatnonzero((arrays["ks"] == 0) & (arrays["g"] == 0)):
            raise ValueError(f"{name('ks', i)} = 0.0 and {name('g', i)} = 0.0: at least one "
                             "reaching gain must be > 0")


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
