"""Sliding-mode (SMC) and fuzzy sliding-mode (FSMC) tracking law of Section 3, and the reaching
laws beyond the paper.

    e = q_des - q,  s = e_dot + Kp e + Ki int(e) dt                         (Eq. 20-22)
    Q = H(q) (qdd_des + Kp e_dot + Ki e + Ks s + G f(s)) + C(q, qd) qd     (Eq. 24-26)

with f, by ``mode`` (equations also in fmus/controller/README.md):

- ``SMC``: f = sgn(s) (the paper's);
- ``FSMC``: f = the paper's fuzzy map (``spacerobot.fuzzy``: exactly sat(s, 5));
- ``BLSMC``: boundary-layer SMC, f = sat(s / phi), phi = ``ReachingLaw.boundary_layer``;
- ``NFSMC``: a genuinely nonlinear fuzzy map: the paper's input sets, output singletons
  ``ReachingLaw.singletons`` (default steeper than the identity near 0, saturating);
- ``STSMC``: super-twisting (second-order) SMC, f = lambda |s|^(1/2) sgn(s) + v with
  dv/dt = alpha sgn(s), v a state of the controller (advanced by ``advance_twisting``);
- ``FREE``: free-floating: the base's channels are zero (thrusters off) and the joints follow
  qdd_m,cmd (the FSMC law on the joints) through the reduced inertia of the free-floating
  system: qdd_b = -H_bb^-1 (H_bm qdd_m,cmd + c_b), Q_m = H_mb qdd_b + H_mm qdd_m,cmd + c_m,
  so the base reacts and the system's momentum is conserved.
 The printed Eq. 26 adds tau_d and du a second time;
the controller cannot know tau_d, so they are left out. H and C are the controller's own nominal
model (a ``RobotDynamics`` of its own description), evaluated in one recursive Newton-Euler pass.
The output is the physical actuation u (base force inertial, base torque body, joint torques),
see ``spacerobot.dynamics``. The integral of e is advanced by the caller (``integrate_error``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .dynamics import RobotDynamics, actuation
from .fuzzy import FuzzyMap

#: every controller mode; the paper's two first
MODES = ("FSMC", "SMC", "BLSMC", "NFSMC", "STSMC", "FREE")
PAPER_MODES = ("FSMC", "SMC")
N_BASE = 6


@dataclass(frozen=True)
class ReachingLaw:
    """Parameters of the reaching laws beyond the paper (module docstring).

    ``boundary_layer`` phi (1/s, > 0) of BLSMC; ``singletons`` the NFSMC map's 7 output
    singletons NL..PL (increasing, odd: c_k = -c_(6-k)); super-twisting ``st_lambda`` (> 0) and
    ``st_alpha`` (1/s, > 0)."""

    boundary_layer: float = 0.5
    singletons: tuple = (-5.0, -4.5, -3.5, 0.0, 3.5, 4.5, 5.0)
    st_lambda: float = 1.5
    st_alpha: float = 1.1

    def validate(self) -> None:
        """Raise ValueError naming the parameter that makes a law undefined."""
        for field_name, name in (("boundary_layer", "boundary_layer"),
                                 ("st_lambda", "supertwisting.lambda"),
                                 ("st_alpha", "supertwisting.alpha")):
            v = getattr(self, field_name)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"{name} = {v!r}: must be a finite number > 0")
        c = np.asarray(self.singletons, dtype=float)
        if c.shape != (7,) or not np.all(np.isfinite(c)):
            raise ValueError(f"nonlinear_fuzzy.* = {self.singletons!r}: need 7 finite numbers")
        if np.any(np.diff(c) < 0):
            raise ValueError(f"nonlinear_fuzzy.* = {tuple(map(float, c))!r}: the singletons NL..PL "
                             "must not decrease")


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


def switching_term(s, mode: str, fuzzy: FuzzyMap, reaching: "ReachingLaw | None" = None,
                   v=None) -> np.ndarray:
    """f(s) of ``mode`` (module docstring): sgn(s) for SMC (sgn(0) = 0), the fuzzy map for FSMC
    and FREE, sat(s / phi), the nonlinear fuzzy map, or lambda |s|^(1/2) sgn(s) + v (STSMC;
    ``v`` the twisting state, default 0)."""
    reaching = reaching or ReachingLaw()
    if mode == "SMC":
        return np.sign(s)
    if mode in ("FSMC", "FREE"):
        return fuzzy(s)
    if mode == "BLSMC":
        return np.clip(s / reaching.boundary_layer, -1.0, 1.0)
    if mode == "NFSMC":
        return nonlinear_map(fuzzy, reaching)(s)
    if mode == "STSMC":
        twist = reaching.st_lambda * np.sqrt(np.abs(s)) * np.sign(s)
        return twist if v is None else twist + v
    raise ValueError(f"mode = {mode!r}: must be one of {', '.join(MODES)}")


def nonlinear_map(fuzzy: FuzzyMap, reaching: "ReachingLaw") -> FuzzyMap:
    """NFSMC's map: ``fuzzy``'s input sets with ``reaching.singletons`` as output singletons."""
    return dataclasses.replace(fuzzy, singletons=tuple(map(float, reaching.singletons)))


def advance_twisting(v, s, h: float, mode: str, reaching: "ReachingLaw") -> np.ndarray:
    """Advance STSMC's state v over one communication step of h seconds, s held:
    v + h alpha sgn(s) (forward Euler, as ``integrate_error``); unchanged for other modes."""
    if mode != "STSMC":
        return v
    return v + h * reaching.st_alpha * np.sign(s)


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
    reaching: ReachingLaw = field(default_factory=ReachingLaw)

    def __post_init__(self):
        self.gains.validate()
        self.reaching.validate()
        switching_term(np.zeros(1), self.mode, self.fuzzy, self.reaching)
        if self.mode == "NFSMC":  # built once, not at every call
            self._nonlinear = nonlinear_map(self.fuzzy, self.reaching)

    def _switching(self, s, v):
        if self.mode == "NFSMC":
            return self._nonlinear(s)
        return switching_term(s, self.mode, self.fuzzy, self.reaching, v)

    def generalized_force(self, q, qd, q_des, qd_des, qdd_des, e_int, v=None):
        """Return (Q, s): the commanded generalized force and the sliding surfaces
        (``v``: STSMC's twisting state, default 0)."""
        e, e_dot = q_des - q, qd_des - qd
        s = sliding_surface(e, e_dot, e_int, self.gains)
        g = self.gains
        qdd_cmd = (qdd_des + g.kp * e_dot + g.ki * e + g.ks * s + g.g * self._switching(s, v))
        if self.mode == "FREE":
            return self.free_floating_force(q, qd, qdd_cmd), s
        return self.model.inverse_dynamics(q, qd, qdd_cmd), s

    def free_floating_force(self, q, qd, qdd_cmd) -> np.ndarray:
        """Q with zero base entries whose joint entries give the joints ``qdd_cmd[6:]`` when
        the base is left free (module docstring, FREE)."""
        h, c = self.model.mass_matrix(q), self.model.bias_forces(q, qd)
        b, m = slice(0, N_BASE), slice(N_BASE, None)
        qdd = np.array(qdd_cmd, dtype=float)
        qdd[b] = -np.linalg.solve(h[b, b], h[b, m] @ qdd[m] + c[b])
        force = self.model.inverse_dynamics(q, qd, qdd)
        force[b] = 0.0
        return force

    def output(self, q, qd, q_des, qd_des, qdd_des, e_int, v=None):
        """Return (u, s): physical actuation (6 + n) and sliding surfaces (6 + n)."""
        force, s = self.generalized_force(q, qd, q_des, qd_des, qdd_des, e_int, v)
        return actuation(q, force), s
