"""Test oracle: the paper's Lagrangian dynamics (Section 2, Eq. 3 and 7-13) in plain numpy,
independent of the code under test.

It imports nothing from ``spacerobot``: it reads the robot file itself
(``spacerobot/data/robot.toml``, with ``tomllib``) or the FMUs' flat parameter names
(``base.mass``, ``link2.Iyy``, ``link1.dh_alpha``, ... : the interface the FMUs declare), and
assembles on its own

* the inertia tensors, I = [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]] about each CoM in
  the body's frame (base: body frame, link i: DH frame i), from the named scalars;
* the base attitude R = Rz(psi) Ry(theta) Rx(phi) (base to inertial, the matrix expanded in
  Eq. 1); the body rate omega_body = E(phi, theta) eta_dot is *derived* here column by column
  (omega_body = phi_dot e_x + Rx(phi)^T theta_dot e_y + (Ry(theta) Rx(phi))^T psi_dot e_z);
* the DH frames as the product of the four elementary transforms of Eq. 3,
  T_i = Rz(th_i) Tz(d_i) Tx(l_i) Rx(alpha_i); DH frame 0 is the base frame moved to the mount;
  joint i turns about z of DH frame i-1 (k_i) at its origin (p_i); link i's CoM is ``com`` in
  DH frame i and its inertia is given in DH frame i (Eq. 12: I_i = R_i I_i^CM R_i^T);
* link velocities by Eq. 8-9: v_i = v_b + omega_b x (r_i - r_0) + sum_j k_j x (r_i - p_j) th_j',
  omega_i = omega_b + sum_j k_j th_j', i.e. the Jacobians J_Ti, J_Ri of Section 2.3;
* H(q) = sum_i m_i J_vi^T J_vi + J_wi^T I_i J_wi (base included), with
  omega_b = R E eta_dot mapping the Euler rates to the inertial base angular velocity;
* C(q, qd) from the Christoffel symbols of H, with dH/dq_k by the complex-step derivative
  (exact to rounding: no subtractive cancellation, step 1e-30);
* the generalized force of the physical actuation by virtual power (Q = sum J^T wrench), and
  the equations of motion H qdd = Q - C qd. For integration, ``bias`` evaluates C qd by
  d'Alembert's principle instead (sum_i J_i^T (m_i Jdot_vi qd, I_i Jdot_wi qd + w_i x I_i w_i),
  Jdot qd by one complex step): the same vector as the Christoffel form, ten times cheaper.

All kinematic functions accept complex arrays (no abs, conj or norms inside), which is what
makes the complex step possible. q = [x, y, z, phi, theta, psi, th1, ..., thn].
Conventions (frames, channels, the choices the paper leaves open): docs/conventions.md.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Mapping

import numpy as np

#: The project's robot file, read here with tomllib (no import of the code under test).
ROBOT_FILE = Path(__file__).resolve().parent.parent / "spacerobot" / "data" / "robot.toml"
COMPLEX_STEP = 1e-30
_AXES = ("x", "y", "z")


# -- the robot, as plain numbers --------------------------------------------------------------
@dataclass(frozen=True)
class Body:
    """Mass (kg), diagonal (Ixx, Iyy, Izz) and products (Ixy, Ixz, Iyz) about the CoM in the
    body's frame (kg m^2), CoM in the body's frame (m; the base's is its origin)."""

    mass: float
    diagonal: tuple[float, float, float]
    products: tuple[float, float, float] = (0.0, 0.0, 0.0)
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @cached_property
    def tensor(self) -> np.ndarray:
        """The 3x3 inertia tensor, assembled here from the six named scalars."""
        ixx, iyy, izz = self.diagonal
        ixy, ixz, iyz = self.products
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


@dataclass(frozen=True)
class Robot:
    """Base body, joint-1 mount in the base frame (m), links and their DH rows (alpha rad,
    l m, d m)."""

    base: Body
    mount: tuple[float, float, float]
    links: tuple[Body, ...]
    dh: tuple[tuple[float, float, float], ...]

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def bodies(self) -> tuple[Body, ...]:
        return (self.base,) + self.links

    @property
    def total_mass(self) -> float:
        return float(sum(b.mass for b in self.bodies))

    def with_body(self, index: int, **changes) -> "Robot":
        """Copy with body ``index`` (0 = base, i = link i) changed (mass=, diagonal=, ...)."""
        if index == 0:
            return replace(self, base=replace(self.base, **changes))
        links = list(self.links)
        links[index - 1] = replace(links[index - 1], **changes)
        return replace(self, links=tuple(links))


def _triple(values, where: str) -> tuple[float, float, float]:
    values = tuple(float(v) for v in values)
    if len(values) != 3:
        raise ValueError(f"{where}: expected 3 numbers, got {len(values)}")
    return values


def from_toml(raw: Mapping) -> Robot:
    """A Robot from the parsed robot.toml layout ({"base": {...}, "links": [{...}, ...]})."""
    b = raw["base"]
    base = Body(float(b["mass"]), _triple(b["inertia"], "base.inertia"),
                _triple(b.get("products", (0, 0, 0)), "base.products"))
    links, dh = [], []
    for i, link in enumerate(raw["links"], start=1):
        links.append(Body(float(link["mass"]), _triple(link["inertia"], f"link{i}.inertia"),
                          _triple(link.get("products", (0, 0, 0)), f"link{i}.products"),
                          _triple(link["com"], f"link{i}.com")))
        dh.append((float(link["dh"]["alpha"]), float(link["dh"]["l"]), float(link["dh"]["d"])))
    return Robot(base, _triple(b["mount"], "base.mount"), tuple(links), tuple(dh))


def load(path: Path | str = ROBOT_FILE) -> Robot:
    """Read a robot file (default: the paper's Tables 2 and 3 as the project ships them)."""
    with open(path, "rb") as f:
        return from_toml(tomllib.load(f))


def from_parameters(values: Mapping[str, float], prefix: str = "") -> Robot:
    """A Robot from the FMUs' flat parameter names (``prefix`` e.g. "model." for the
    Controller's model); the number of links is the number of ``link<i>.mass`` names."""
    v = {k[len(prefix):]: float(x) for k, x in values.items()
         if k.startswith(prefix) and not isinstance(x, (str, bool))}
    n = 0
    while f"link{n + 1}.mass" in v:
        n += 1

    def body(p, com=True):
        return Body(v[f"{p}.mass"], tuple(v[f"{p}.I{a}{a}"] for a in _AXES),
                    (v[f"{p}.Ixy"], v[f"{p}.Ixz"], v[f"{p}.Iyz"]),
                    tuple(v[f"{p}.com_{a}"] for a in _AXES) if com else (0.0, 0.0, 0.0))

    return Robot(body("base", com=False), tuple(v[f"base.mount_{a}"] for a in _AXES),
                 tuple(body(f"link{i}") for i in range(1, n + 1)),
                 tuple((v[f"link{i}.dh_alpha"], v[f"link{i}.dh_l"], v[f"link{i}.dh_d"])
                       for i in range(1, n + 1)))


def to_parameters(robot: Robot, prefix: str = "") -> dict[str, float]:
    """The FMUs' flat parameter names of ``robot`` (inverse of ``from_parameters``)."""
    out = {}
    for name, body in zip(["base"] + [f"link{i}" for i in range(1, robot.n + 1)], robot.bodies):
        out[f"{prefix}{name}.mass"] = body.mass
        for a, value in zip(_AXES, body.diagonal):
            out[f"{prefix}{name}.I{a}{a}"] = value
        for key, value in zip(("Ixy", "Ixz", "Iyz"), body.products):
            out[f"{prefix}{name}.{key}"] = value
        if name != "base":
            for a, value in zip(_AXES, body.com):
                out[f"{prefix}{name}.com_{a}"] = value
    for a, value in zip(_AXES, robot.mount):
        out[f"{prefix}base.mount_{a}"] = value
    for i, (alpha, l, d) in enumerate(robot.dh, start=1):
        out.update({f"{prefix}link{i}.dh_alpha": alpha, f"{prefix}link{i}.dh_l": l,
                    f"{prefix}link{i}.dh_d": d})
    return out


def parametric_change(robot: Robot) -> Robot:
    """The paper's parametric-change plant (Section 5): m_base = 90 kg, I_base = 27 kg m^2 on
    each axis; m3 = 11 kg, I3 = (0.0088, 0.88, 0.88) kg m^2."""
    robot = robot.with_body(0, mass=90.0, diagonal=(27.0, 27.0, 27.0))
    return robot.with_body(3, mass=11.0, diagonal=(0.0088, 0.88, 0.88))


_CACHE: dict = {}


def as_robot(robot) -> Robot:
    """Accept a Robot, a path to a robot file, a flat parameter mapping, or any object with
    ``to_parameters()`` (the project's description: only its named numbers are read)."""
    if isinstance(robot, Robot):
        return robot
    if isinstance(robot, (str, Path)):
        return load(robot)
    values = robot if isinstance(robot, Mapping) else robot.to_parameters()
    key = tuple(sorted(values.items()))
    if key not in _CACHE:
        _CACHE[key] = from_parameters(values)
    return _CACHE[key]


# -- elementary rotations and transforms (complex-safe) -------------------------------------
def _dtype(*xs):
    return np.result_type(*xs, float)


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=_dtype(a))


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=_dtype(a))


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=_dtype(a))


def homogeneous(rot=None, trans=None, dtype=float):
    t = np.eye(4, dtype=dtype)
    if rot is not None:
        t = t.astype(np.result_type(rot, dtype))
        t[:3, :3] = rot
    if trans is not None:
        t = t.astype(np.result_type(t, np.asarray(trans)))
        t[:3, 3] = trans
    return t


def skew(r):
    """r^x of Section 2.2: skew(r) @ v = r x v."""
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def base_rotation(euler):
    """Base-to-inertial R = Rz(psi) Ry(theta) Rx(phi) (Eq. 1, expanded matrix)."""
    phi, theta, psi = euler
    return rz(psi) @ ry(theta) @ rx(phi)


def euler_rate_matrix(euler):
    """E with omega_body = E eta_dot, derived from the rotation sequence (see module doc)."""
    phi, theta, _ = euler
    ex, ey, ez = np.eye(3)
    cols = [ex.astype(_dtype(phi)), rx(phi).T @ ey, (ry(theta) @ rx(phi)).T @ ez]
    return np.stack(cols, axis=1)


def dh_matrix(theta, alpha, l, d):
    """T = Rz(theta) Tz(d) Tx(l) Rx(alpha) as a product of the four elementary transforms."""
    return (homogeneous(rot=rz(theta)) @ homogeneous(trans=np.array([0.0, 0.0, d]))
            @ homogeneous(trans=np.array([l, 0.0, 0.0])) @ homogeneous(rot=rx(alpha)))


def dh_matrix_eq3(theta, alpha, l, d):
    """The closed-form T_i exactly as printed in Eq. 3."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, l * ct],
                     [st, ct * ca, -ct * sa, l * st],
                     [0, sa, ca, d],
                     [0, 0, 0, 1]], dtype=_dtype(theta))


# -- kinematics -------------------------------------------------------------------------------
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _poses(robot: Robot, q):
    """(R, p) of [base, DH frame 0, ..., DH frame n]: each DH step is the product
    Rz(th) Tz(d) Tx(l) Rx(alpha), i.e. rotation Rz(th) Rx(alpha), translation Rz(th) (l, 0, d)."""
    rot, pos = base_rotation(q[3:6]), np.asarray(q[0:3])
    out = [(rot, pos), (rot, pos + rot @ np.asarray(robot.mount, dtype=float))]
    for theta, (alpha, l, d) in zip(q[6:], robot.dh):
        rot, pos = out[-1]
        turn = rz(theta)
        out.append((rot @ turn @ rx(alpha), pos + rot @ (turn @ np.array([l, 0.0, d]))))
    return out


def frames(robot, q):
    """Inertial poses [base, DH frame 0, DH frame 1, ..., DH frame n] (4x4 each)."""
    return [homogeneous(rot=r, trans=p) for r, p in _poses(as_robot(robot), q)]


def _coms(robot: Robot, poses):
    return [poses[0][1]] + [poses[i + 2][0] @ np.asarray(link.com, dtype=float) + poses[i + 2][1]
                            for i, link in enumerate(robot.links)]


def link_coms(robot, q):
    """Inertial CoM positions [r_0 (base), r_1, ..., r_n]."""
    robot = as_robot(robot)
    return _coms(robot, _poses(robot, q))


def center_of_mass(robot, q) -> np.ndarray:
    """System CoM (m, inertial)."""
    robot = as_robot(robot)
    return sum(b.mass * r for b, r in zip(robot.bodies, link_coms(robot, q))) / robot.total_mass


def end_effector(robot, q) -> np.ndarray:
    """End-effector position (m, inertial): origin of the last DH frame."""
    return _poses(as_robot(robot), q)[-1][1]


def _kinematics(robot: Robot, q):
    """Poses, CoMs, Jacobians [(J_v, J_w)] per body (3 x (6 + n) each), inertial inertias."""
    n = robot.n
    poses = _poses(robot, q)
    r = _coms(robot, poses)
    re = poses[0][0] @ euler_rate_matrix(q[3:6])       # omega_b = re @ eta_dot
    k = [poses[j + 1][0][:, 2] for j in range(n)]      # joint j+1 axis: z of DH frame j
    p = [poses[j + 1][1] for j in range(n)]            # joint j+1 position: origin of DH frame j
    dtype = _dtype(re)
    jac = []
    for i in range(n + 1):                              # body 0 = base, i = link i
        jv = np.zeros((3, 6 + n), dtype=dtype)
        jw = np.zeros((3, 6 + n), dtype=dtype)
        jv[:, 0:3] = np.eye(3)
        jv[:, 3:6] = -skew(r[i] - r[0]) @ re           # omega_b x (r_i - r_0)
        jw[:, 3:6] = re
        for j in range(i):                              # J_Ti and J_Ri columns
            jv[:, 6 + j] = _cross(k[j], r[i] - p[j])
            jw[:, 6 + j] = k[j]
        jac.append((jv, jw))
    rots = [poses[0][0]] + [rot for rot, _ in poses[2:]]
    inert = [rot @ b.tensor @ rot.T for rot, b in zip(rots, robot.bodies)]
    return poses, r, jac, inert


def jacobians(robot, q):
    """[(J_v, J_w)] per body (base first), each 3 x (6 + n), mapping qd to the inertial CoM
    velocity and angular velocity (Eq. 8, 9 with omega_b = R E eta_dot)."""
    return _kinematics(as_robot(robot), q)[2]


def inertial_inertias(robot, q):
    """[I_0, I_1, ..., I_n] about each CoM in the inertial frame (Eq. 12)."""
    return _kinematics(as_robot(robot), q)[3]


def masses(robot):
    return [b.mass for b in as_robot(robot).bodies]


# -- dynamics ---------------------------------------------------------------------------------
def mass_matrix(robot, q):
    """H(q) = sum_i m_i J_vi^T J_vi + J_wi^T I_i J_wi (Eq. 11, 13 with the Euler-rate map)."""
    robot = as_robot(robot)
    return _mass_matrix_of(robot, _kinematics(robot, q))


def paper_block_mass_matrix(robot, q):
    """H in the paper's velocity coordinates [v_b, omega_b (inertial), th_dot] by the block
    formulas of Eq. 11, with the two misprints corrected:
    H_wm = sum (I_i J_Ri + m_i r_0i^x J_Ti) (the printed 'm_i r_0i J_Ti' lacks the ^x), and
    H_bm = [H_vm; H_wm] (Eq. 13 prints [H_vw^T; H_wm^T]). r_0i = r_i - r_0."""
    robot = as_robot(robot)
    n = robot.n
    _, r, jac, inert = _kinematics(robot, q)
    m = masses(robot)
    jt = [jv[:, 6:] for jv, _ in jac[1:]]
    jr = [jw[:, 6:] for _, jw in jac[1:]]
    r0 = [skew(r[i + 1] - r[0]) for i in range(n)]
    hv = sum(m) * np.eye(3)
    hvw = -sum(m[i + 1] * r0[i] for i in range(n))
    hvm = sum(m[i + 1] * jt[i] for i in range(n))
    hw = inert[0] + sum(inert[i + 1] - m[i + 1] * r0[i] @ r0[i] for i in range(n))
    hwm = sum(inert[i + 1] @ jr[i] + m[i + 1] * r0[i] @ jt[i] for i in range(n))
    hm = sum(jr[i].T @ inert[i + 1] @ jr[i] + m[i + 1] * jt[i].T @ jt[i] for i in range(n))
    return np.block([[hv, hvw, hvm], [hvw.T, hw, hwm], [hvm.T, hwm.T, hm]])


def velocity_map(robot, q):
    """T with [v_b, omega_b, th_dot] = T qd (so H(q) = T^T H_paper T)."""
    n = as_robot(robot).n
    t = np.eye(6 + n, dtype=_dtype(q))
    t[3:6, 3:6] = base_rotation(q[3:6]) @ euler_rate_matrix(q[3:6])
    return t


def mass_matrix_derivatives(robot, q):
    """dH/dq_k for every k, shape (nq, nq, nq) with [k] = dH/dq_k, by complex step."""
    robot = as_robot(robot)
    q = np.asarray(q, dtype=float)
    out = []
    for k in range(q.size):
        qc = q.astype(complex)
        qc[k] += 1j * COMPLEX_STEP
        out.append(mass_matrix(robot, qc).imag / COMPLEX_STEP)
    return np.array(out)


def christoffel_c(robot, q, qd, dh=None):
    """C(q, qd) with C_ij = sum_k G_ijk qd_k, G_ijk = (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) / 2."""
    dh = mass_matrix_derivatives(robot, q) if dh is None else dh   # dh[k, i, j] = dH_ij/dq_k
    qd = np.asarray(qd, dtype=float)
    term1 = np.einsum("kij,k->ij", dh, qd)          # sum_k dH_ij/dq_k qd_k  (= H_dot)
    term2 = np.einsum("jik,k->ij", dh, qd)          # sum_k dH_ik/dq_j qd_k
    term3 = np.einsum("ijk,k->ij", dh, qd)          # sum_k dH_jk/dq_i qd_k
    return 0.5 * (term1 + term2 - term3)


def mass_matrix_rate(robot, q, qd, dh=None):
    """H_dot = sum_k dH/dq_k qd_k."""
    dh = mass_matrix_derivatives(robot, q) if dh is None else dh
    return np.einsum("kij,k->ij", dh, np.asarray(qd, dtype=float))


def _mass_matrix_of(robot: Robot, kin):
    _, _, jac, inert = kin
    h = 0
    for (jv, jw), body, inertia in zip(jac, robot.bodies, inert):
        h = h + body.mass * jv.T @ jv + jw.T @ inertia @ jw
    return h


def _bias_of(robot: Robot, kin, kin_c, qd):
    _, _, jac, inert = kin
    out = np.zeros(qd.size)
    for (jv, jw), (jvc, jwc), body, inertia in zip(jac, kin_c[2], robot.bodies, inert):
        a_v = (jvc @ qd).imag / COMPLEX_STEP            # Jdot_v qd
        a_w = (jwc @ qd).imag / COMPLEX_STEP            # Jdot_w qd
        w = jw @ qd
        out += body.mass * jv.T @ a_v + jw.T @ (inertia @ a_w + _cross(w, inertia @ w))
    return out


def _force_of(kin, q, u):
    jv0, jw0 = kin[2][0]
    out = jv0.T @ u[0:3] + jw0.T @ (kin[0][0][0] @ u[3:6])
    out[6:] += u[6:]
    return out


def bias(robot, q, qd) -> np.ndarray:
    """C(q, qd) qd by d'Alembert's principle: sum_i J_vi^T m_i (Jdot_vi qd) +
    J_wi^T (I_i Jdot_wi qd + w_i x I_i w_i), with Jdot qd = d(J qd)/dq . qd by one complex step
    along qd. Equal to ``christoffel_c(...) @ qd`` (tests/test_oracle_self.py)."""
    robot = as_robot(robot)
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    return _bias_of(robot, _kinematics(robot, q),
                    _kinematics(robot, q + 1j * COMPLEX_STEP * qd), qd)


def generalized_force(robot, q, u) -> np.ndarray:
    """Q of the physical actuation u = [f (N, inertial, through the base CoM), tau (N m, base
    body frame), joint torques (N m)], by virtual power: Q = J_v0^T f + J_w0^T (R tau) + tau_m
    (a joint torque acts on link i and, reacting, on link i-1; its net generalized force is
    itself on th_i)."""
    robot = as_robot(robot)
    return _force_of(_kinematics(robot, q), q, np.asarray(u, dtype=float))


def actuation(robot, q, force) -> np.ndarray:
    """The physical actuation u whose generalized force is ``force`` (inverse of the above):
    f = Q[0:3]; the body torque solves E^T tau = Q[3:6] (J_w0 = R E on the Euler columns)."""
    force = np.asarray(force, dtype=float)
    u = force.copy()
    u[3:6] = np.linalg.solve(euler_rate_matrix(q[3:6]).T, force[3:6])
    return u


def inverse_dynamics(robot, q, qd, qdd) -> np.ndarray:
    """Generalized force H qdd + C qd."""
    robot = as_robot(robot)
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    kin = _kinematics(robot, q)
    return (_mass_matrix_of(robot, kin) @ qdd
            + _bias_of(robot, kin, _kinematics(robot, q + 1j * COMPLEX_STEP * qd), qd))


def forward_dynamics(robot, q, qd, u) -> np.ndarray:
    """qdd = H^-1 (Q(u) - C qd) for the physical actuation u."""
    robot = as_robot(robot)
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    kin = _kinematics(robot, q)
    kin_c = _kinematics(robot, q + 1j * COMPLEX_STEP * qd)
    return np.linalg.solve(_mass_matrix_of(robot, kin),
                           _force_of(kin, q, np.asarray(u, dtype=float))
                           - _bias_of(robot, kin, kin_c, qd))


def kinetic_energy(robot, q, qd):
    """T = qd^T H qd / 2 (Eq. 7)."""
    qd = np.asarray(qd, dtype=float)
    return 0.5 * qd @ mass_matrix(robot, q) @ qd


def momenta(robot, q, qd):
    """Linear momentum, angular momentum about the system CoM (inertial frame), system CoM."""
    robot = as_robot(robot)
    qd = np.asarray(qd, dtype=float)
    _, r, jac, inert = _kinematics(robot, q)
    m = masses(robot)
    com = sum(mi * ri for mi, ri in zip(m, r)) / sum(m)
    lin, ang = np.zeros(3), np.zeros(3)
    for (jv, jw), mi, ri, inertia in zip(jac, m, r, inert):
        v, w = jv @ qd, jw @ qd
        lin = lin + mi * v
        ang = ang + inertia @ w + mi * _cross(ri - com, v)
    return lin, ang, com


# -- time integration (scipy), inputs held per interval as a co-simulation step holds them ----
def simulate_held(robot, x0, times, inputs, rtol: float = 1e-12, atol: float = 1e-12):
    """States x = [q, qd] at ``times`` (N,), starting from x0, with the actuation ``inputs[k]``
    (N, 6 + n) held over [times[k], times[k + 1]] (zero-order hold, as a plant FMU holds its
    inputs over a communication step). Integrated by scipy's DOP853 at rtol/atol."""
    from scipy.integrate import solve_ivp
    robot = as_robot(robot)
    nq = 6 + robot.n
    x = np.asarray(x0, dtype=float)
    out = [x]

    def rhs(t, x, u):
        return np.concatenate((x[nq:], forward_dynamics(robot, x[:nq], x[nq:], u)))

    for k in range(len(times) - 1):
        sol = solve_ivp(rhs, (times[k], times[k + 1]), x, method="DOP853", rtol=rtol, atol=atol,
                        args=(np.asarray(inputs[k], dtype=float),))
        if not sol.success:
            raise RuntimeError(f"oracle integration failed at t = {times[k]!r}: {sol.message}")
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out)

