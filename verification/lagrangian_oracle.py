"""Test oracle: the paper's own Lagrangian dynamics (Section 2, Eq. 3 and 7-13) in plain numpy.

Independent of ``spacerobot.dynamics`` (pinocchio), ``spacerobot.kinematics`` and
``spacerobot.attitude``: it shares only the parameter container ``spacerobot.robot``.
Everything here is written from the paper and ``docs/conventions.md``:

* base attitude R = Rz(psi) Ry(theta) Rx(phi) (base to inertial, the matrix expanded in Eq. 1);
  the body rate omega_body = E(phi, theta) eta_dot is *derived* here column by column
  (omega_body = phi_dot e_x + Rx(phi)^T theta_dot e_y + (Ry(theta) Rx(phi))^T psi_dot e_z),
  not copied from a formula;
* DH frames as the product of the four elementary transforms of Eq. 3,
  T_i = Rz(th_i) Tz(d_i) Tx(l_i) Rx(alpha_i); DH frame 0 is the base frame moved to the mount;
  joint i turns about z of DH frame i-1 (k_i) at its origin (p_i); link i's CoM is ``com`` in
  DH frame i and its inertia is given in DH frame i (Eq. 12: I_i = R_i I_i^CM R_i^T);
* link velocities by Eq. 8-9: v_i = v_b + omega_b x (r_i - r_0) + sum_j k_j x (r_i - p_j) th_j',
  omega_i = omega_b + sum_j k_j th_j', i.e. the Jacobians J_Ti, J_Ri of Section 2.3;
* H(q) = sum_i m_i J_vi^T J_vi + J_wi^T I_i J_wi (base included), with
  omega_b = R E eta_dot mapping the Euler rates to the inertial base angular velocity;
* C(q, qd) from the Christoffel symbols of H, with dH/dq_k by the complex-step derivative
  (exact to rounding: no subtractive cancellation, step 1e-30).

All functions accept complex arrays (no abs, conj or norms inside), which is what makes the
complex step possible. q = [x, y, z, phi, theta, psi, th1, th2, th3].
"""
from __future__ import annotations

import numpy as np

from spacerobot.robot import RobotDescription

COMPLEX_STEP = 1e-30


# -- elementary rotations and transforms (complex-safe) -------------------------------------
def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.result_type(a, float))


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.result_type(a, float))


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.result_type(a, float))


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
    cols = [ex.astype(np.result_type(phi, float)), rx(phi).T @ ey, (ry(theta) @ rx(phi)).T @ ez]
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
                     [0, 0, 0, 1]], dtype=np.result_type(theta, float))


# -- kinematics -------------------------------------------------------------------------------
def frames(desc: RobotDescription, q):
    """Inertial poses [base, DH frame 0, DH frame 1, ..., DH frame n] (4x4 each)."""
    base = homogeneous(rot=base_rotation(q[3:6]), trans=q[0:3])
    out = [base, base @ homogeneous(trans=np.asarray(desc.mount, dtype=float))]
    for theta, link in zip(q[6:], desc.links):
        out.append(out[-1] @ dh_matrix(theta, link.dh.alpha, link.dh.l, link.dh.d))
    return out


def link_coms(desc: RobotDescription, q):
    """Inertial CoM positions [r_0 (base), r_1, ..., r_n]."""
    f = frames(desc, q)
    return [f[0][:3, 3]] + [f[i + 2][:3, :3] @ np.asarray(link.com, dtype=float) + f[i + 2][:3, 3]
                            for i, link in enumerate(desc.links)]


def jacobians(desc: RobotDescription, q):
    """[(J_v, J_w)] per body (base first), each 3 x (6 + n), mapping qd to the inertial CoM
    velocity and angular velocity (Eq. 8, 9 with omega_b = R E eta_dot)."""
    n = desc.n_joints
    f = frames(desc, q)
    r = link_coms(desc, q)
    re = f[0][:3, :3] @ euler_rate_matrix(q[3:6])      # omega_b = re @ eta_dot
    k = [f[j + 1][:3, 2] for j in range(n)]            # joint j+1 axis: z of DH frame j
    p = [f[j + 1][:3, 3] for j in range(n)]            # joint j+1 position: origin of DH frame j
    dtype = np.result_type(re, float)
    out = []
    for i in range(n + 1):                              # body 0 = base, i = link i
        jv = np.zeros((3, 6 + n), dtype=dtype)
        jw = np.zeros((3, 6 + n), dtype=dtype)
        jv[:, 0:3] = np.eye(3)
        jv[:, 3:6] = -skew(r[i] - r[0]) @ re           # omega_b x (r_i - r_0)
        jw[:, 3:6] = re
        for j in range(i):                              # J_Ti and J_Ri columns
            jv[:, 6 + j] = np.cross(k[j], r[i] - p[j])
            jw[:, 6 + j] = k[j]
        out.append((jv, jw))
    return out


def inertial_inertias(desc: RobotDescription, q):
    """[I_0, I_1, ..., I_n] about each CoM in the inertial frame (Eq. 12)."""
    f = frames(desc, q)
    bodies = [(f[0], desc.base)] + [(f[i + 2], link.body) for i, link in enumerate(desc.links)]
    return [t[:3, :3] @ b.inertia_matrix() @ t[:3, :3].T for t, b in bodies]


def masses(desc: RobotDescription):
    return [desc.base.mass] + [link.body.mass for link in desc.links]


# -- dynamics ---------------------------------------------------------------------------------
def mass_matrix(desc: RobotDescription, q):
    """H(q) = sum_i m_i J_vi^T J_vi + J_wi^T I_i J_wi (Eq. 11, 13 with the Euler-rate map)."""
    h = 0
    for (jv, jw), m, inertia in zip(jacobians(desc, q), masses(desc), inertial_inertias(desc, q)):
        h = h + m * jv.T @ jv + jw.T @ inertia @ jw
    return h


def paper_block_mass_matrix(desc: RobotDescription, q):
    """H in the paper's velocity coordinates [v_b, omega_b (inertial), th_dot] by the block
    formulas of Eq. 11, with the two misprints corrected:
    H_wm = sum (I_i J_Ri + m_i r_0i^x J_Ti) (the printed 'm_i r_0i J_Ti' lacks the ^x), and
    H_bm = [H_vm; H_wm] (Eq. 13 prints [H_vw^T; H_wm^T]). r_0i = r_i - r_0."""
    n = desc.n_joints
    jac = jacobians(desc, q)
    inert = inertial_inertias(desc, q)
    m = masses(desc)
    r = link_coms(desc, q)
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


def velocity_map(desc: RobotDescription, q):
    """T with [v_b, omega_b, th_dot] = T qd (so H(q) = T^T H_paper T)."""
    n = desc.n_joints
    t = np.eye(6 + n, dtype=np.result_type(q, float))
    t[3:6, 3:6] = base_rotation(q[3:6]) @ euler_rate_matrix(q[3:6])
    return t


def mass_matrix_derivatives(desc: RobotDescription, q):
    """dH/dq_k for every k, shape (nq, nq, nq) with [k] = dH/dq_k, by complex step."""
    q = np.asarray(q, dtype=float)
    out = []
    for k in range(q.size):
        qc = q.astype(complex)
        qc[k] += 1j * COMPLEX_STEP
        out.append(mass_matrix(desc, qc).imag / COMPLEX_STEP)
    return np.array(out)


def christoffel_c(desc: RobotDescription, q, qd, dh=None):
    """C(q, qd) with C_ij = sum_k G_ijk qd_k, G_ijk = (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) / 2."""
    dh = mass_matrix_derivatives(desc, q) if dh is None else dh   # dh[k, i, j] = dH_ij/dq_k
    qd = np.asarray(qd, dtype=float)
    term1 = np.einsum("kij,k->ij", dh, qd)          # sum_k dH_ij/dq_k qd_k  (= H_dot)
    term2 = np.einsum("jik,k->ij", dh, qd)          # sum_k dH_ik/dq_j qd_k
    term3 = np.einsum("ijk,k->ij", dh, qd)          # sum_k dH_jk/dq_i qd_k
    return 0.5 * (term1 + term2 - term3)


def mass_matrix_rate(desc: RobotDescription, q, qd, dh=None):
    """H_dot = sum_k dH/dq_k qd_k."""
    dh = mass_matrix_derivatives(desc, q) if dh is None else dh
    return np.einsum("kij,k->ij", dh, np.asarray(qd, dtype=float))


def kinetic_energy(desc: RobotDescription, q, qd):
    """T = qd^T H qd / 2 (Eq. 7)."""
    qd = np.asarray(qd, dtype=float)
    return 0.5 * qd @ mass_matrix(desc, q) @ qd


def momenta(desc: RobotDescription, q, qd):
    """Linear momentum and angular momentum about the system CoM (inertial frame)."""
    m = masses(desc)
    r = link_coms(desc, q)
    com = sum(mi * ri for mi, ri in zip(m, r)) / sum(m)
    lin, ang = np.zeros(3), np.zeros(3)
    for (jv, jw), mi, ri, inertia in zip(jacobians(desc, q), m, r, inertial_inertias(desc, q)):
        v, w = jv @ qd, jw @ qd
        lin = lin + mi * v
        ang = ang + inertia @ w + mi * np.cross(ri - com, v)
    return lin, ang, com
