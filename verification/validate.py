"""Physics validation of the plant: independent references and conservation laws.

    python -m verification.validate [--out results/validation] [--no-fmu] [--no-figure]

Runs every check of docs/validation.md, prints a table (check, measured error, tolerance,
pass/fail) and exits 1 if any check fails. It also draws the robot at the start and the end of
the manoeuvre (spacerobot.config.Q_START, Q_END) with its frames, to
docs/figures/robot_frames.png (and to --out if given).

The independent reference for the dynamics is the paper's own Lagrangian formulation in plain
numpy, ``verification/lagrangian_oracle.py``: it reads the robot file itself and imports nothing
from ``spacerobot``; the controller's reference law is ``verification/references.py``. The check
functions below are the single source of the measurements: tests/test_physics_*.py call them
and assert on the same tolerances.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spacerobot import attitude, config, kinematics, robot
from spacerobot.dynamics import RobotDynamics, generalized_force
from spacerobot.integrator import integrate, plant_rhs

ROOT = Path(__file__).resolve().parent.parent
FIGURE = ROOT / "docs" / "figures" / "robot_frames.png"
from . import lagrangian_oracle as oracle
from . import references

#: Initial rates of the free-flight case (paper order, m/s and rad/s): every coordinate moves,
#: the joints turn by 1-3 rad in 20 s, and the pitch stays in [-0.24, 1.13] rad (|cos| > 0.4,
#: well away from the Euler singularity).
FREE_FLIGHT_QD0 = np.array([0.05, -0.03, 0.02, 0.1, 0.02, 0.12, 0.3, -0.25, 0.4])
FREE_FLIGHT_TIME = 20.0

# Tolerances (the WHY of each is in docs/validation.md and in the test docstrings).
TOL_EXACT = 1e-10          # two exact formulations, differing only by rounding (~1e-15)
TOL_FRAME = 1e-12          # poses: products of a few rotations, rounding ~1e-16 * 10 m
TOL_COMPLEX_STEP = 1e-12   # complex-step derivative: exact to rounding
TOL_FREE_FLIGHT = 1e-9     # RK4 h = 1 ms, 20 s: global error ~ h^4 ~ 1e-12 per unit rate
TOL_POWER = 1e-9           # RK4 h = 1 ms on the energy integral, same argument
RK4_ORDER_RATIO = (13.0, 19.0)  # 2^4 = 16 ± 3: asymptotic, with h^5 terms still visible


@dataclass
class Check:
    """One line of the table. ``passed`` is ``measured <= tolerance`` (or within the range)."""

    name: str
    measured: float
    tolerance: float | tuple[float, float]
    unit: str = "rel"
    note: str = ""

    @property
    def passed(self) -> bool:
        if isinstance(self.tolerance, tuple):
            lo, hi = self.tolerance
            return bool(lo <= self.measured <= hi)
        return bool(np.isfinite(self.measured) and self.measured <= self.tolerance)

    def tolerance_text(self) -> str:
        if isinstance(self.tolerance, tuple):
            lo, hi = self.tolerance
            return f">= {lo:g}" if hi == np.inf else f"[{lo:g}, {hi:g}]"
        return "== 0 (bitwise)" if self.tolerance == 0 else f"<= {self.tolerance:.0e}"


def random_states(n: int, seed: int = 20240531, desc=None):
    """n random (q, qd): positions in [-1, 1] m, yaw/roll/joints anywhere in (-pi, pi],
    pitch in [-1.3, 1.3] rad (|cos| > 0.26, away from the Euler singularity), rates ~ N(0, 1)."""
    rng = np.random.default_rng(seed)
    nj = (desc or robot.nominal()).n_joints
    for _ in range(n):
        q = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 1),
                            rng.uniform(-1.3, 1.3, 1), rng.uniform(-np.pi, np.pi, 1 + nj)])
        yield q, rng.normal(size=6 + nj)


def _rel(a, b) -> float:
    """max |a - b| / max |b| (max norms)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# -- 1. two formulations ---------------------------------------------------------------------
def _pair(desc, ref):
    """(project description, oracle robot): by default the nominal robot as the project loads
    it and as the oracle reads robot.toml itself; a given ``desc`` without ``ref`` is read by
    the oracle through its named parameters only (its own tensor and frame assembly)."""
    if desc is None:
        return robot.nominal(), (oracle.load() if ref is None else ref)
    return desc, (oracle.as_robot(desc) if ref is None else ref)


def check_lagrangian(desc=None, n: int = 100, ref=None) -> list[Check]:
    """Runtime (pinocchio) H and C qd against the Lagrangian oracle; properties of H and C."""
    desc, ref = _pair(desc, ref)
    dyn = RobotDynamics(desc)
    e_h = e_block = e_c = e_skew = 0.0
    min_eig = np.inf
    for q, qd in random_states(n, desc=desc):
        h_run, h_ref = dyn.mass_matrix(q), oracle.mass_matrix(ref, q)
        e_h = max(e_h, _rel(h_run, h_ref))
        t = oracle.velocity_map(ref, q)
        e_block = max(e_block, _rel(t.T @ oracle.paper_block_mass_matrix(ref, q) @ t, h_ref))
        dh = oracle.mass_matrix_derivatives(ref, q)
        c = oracle.christoffel_c(ref, q, qd, dh)
        e_c = max(e_c, _rel(dyn.bias_forces(q, qd), c @ qd))
        eig = np.linalg.eigvalsh(h_run)
        min_eig = min(min_eig, float(eig[0] / eig[-1]))
        n_mat = oracle.mass_matrix_rate(ref, q, qd, dh) - 2 * c
        e_skew = max(e_skew, float(np.max(np.abs(n_mat + n_mat.T)) / np.max(np.abs(n_mat))))
    return [
        Check("H(q) pinocchio vs Lagrangian oracle", e_h, TOL_EXACT, note=f"{n} random q"),
        Check("H oracle vs paper block formulas Eq. 11", e_block, TOL_EXACT,
              note="H_wm, H_bm misprints corrected"),
        Check("C(q,qd) qd pinocchio vs Christoffel (complex step)", e_c, TOL_EXACT,
              note=f"{n} random (q, qd)"),
        Check("H positive definite: min eig / max eig", min_eig, (1e-12, np.inf), unit="ratio",
              note="> 0"),
        Check("dH/dt - 2C skew-symmetric", e_skew, TOL_EXACT, note="Christoffel C"),
    ]


# -- 2. forward / inverse dynamics -----------------------------------------------------------
def check_round_trip(desc=None, n: int = 100, ref=None) -> list[Check]:
    """Q -> forward_dynamics -> inverse_dynamics -> Q, and ABA against H^-1 (Q - C qd)."""
    desc, ref = _pair(desc, ref)
    dyn = RobotDynamics(desc)
    rng = np.random.default_rng(7)
    e_trip = e_solve = 0.0
    for q, qd in random_states(n, seed=11, desc=desc):
        force = rng.normal(scale=10.0, size=dyn.nq)
        qdd = dyn.forward_dynamics(q, qd, force)
        e_trip = max(e_trip, _rel(dyn.inverse_dynamics(q, qd, qdd), force))
        h = oracle.mass_matrix(ref, q)
        c = oracle.christoffel_c(ref, q, qd)
        e_solve = max(e_solve, _rel(qdd, np.linalg.solve(h, force - c @ qd)))
    return [Check("inverse_dynamics(forward_dynamics(Q)) = Q", e_trip, TOL_EXACT,
                  note=f"{n} random (q, qd, Q)"),
            Check("forward_dynamics vs oracle H^-1 (Q - C qd)", e_solve, TOL_EXACT,
                  note="cond(H) <= 4.1e2 on these samples")]


# -- 3. kinematics ---------------------------------------------------------------------------
def pinocchio_frames(dyn: RobotDynamics, q) -> dict[str, np.ndarray]:
    """Inertial 4x4 poses from pinocchio: base body, joints 1..n, DH frames 1..n, link CoMs."""
    import pinocchio as pin
    model, data = dyn.model, dyn.data
    pin.forwardKinematics(model, data, q[dyn.model_order])
    pin.updateFramePlacements(model, data)
    out = {"base": data.oMi[6].homogeneous.copy()}
    nj = dyn.desc.n_joints
    for i in range(1, nj + 1):
        jid = model.getJointId(f"joint{i}")
        out[f"joint{i}"] = data.oMi[jid].homogeneous.copy()
        out[f"com{i}"] = data.oMi[jid].act(model.inertias[jid].lever).copy()
    out["ee"] = data.oMf[dyn.ee_frame].homogeneous.copy()
    return out


def check_kinematics(desc=None, n: int = 100, ref=None) -> list[Check]:
    """Pinocchio frames and the project's DH chain against the oracle's DH chain (Eq. 3);
    the Euler-rate map E against the complex-step derivative of R."""
    desc, ref = _pair(desc, ref)
    dyn = RobotDynamics(desc)
    nj = desc.n_joints
    e_pin = e_kin = e_ee = e_eq3 = e_rot = e_e = e_e_own = 0.0
    for q, qd in random_states(n, seed=3, desc=desc):
        poses = oracle.frames(ref, q)          # base, DH 0, DH 1..n
        coms = oracle.link_coms(ref, q)
        pf = pinocchio_frames(dyn, q)
        errs = [np.max(np.abs(pf["base"] - poses[0])), np.max(np.abs(pf["ee"] - poses[-1]))]
        for i in range(1, nj + 1):
            # joint i frame = DH frame i-1 turned by th_i about its z: same origin and z axis
            expect = poses[i] @ oracle.homogeneous(rot=oracle.rz(q[5 + i]))
            errs.append(np.max(np.abs(pf[f"joint{i}"] - expect)))
            # DH frame i = joint i frame, then Tz(d) Tx(l) Rx(alpha): frame of link i
            dhf = pf[f"joint{i}"] @ oracle.dh_matrix(0.0, *ref.dh[i - 1])
            errs.append(np.max(np.abs(dhf - poses[i + 1])))
            errs.append(np.max(np.abs(pf[f"com{i}"] - coms[i])))
        e_pin = max(e_pin, max(errs))
        own = kinematics.frame_transforms(desc, q)
        e_kin = max(e_kin, max(np.max(np.abs(a - b)) for a, b in zip(own, poses)))
        e_kin = max(e_kin, np.max(np.abs(kinematics.link_com_positions(desc, q) - np.array(coms))))
        e_ee = max(e_ee, np.max(np.abs(dyn.end_effector_position(q) - poses[-1][:3, 3])),
                   np.max(np.abs(kinematics.end_effector_position(desc, q) - poses[-1][:3, 3])))
        for theta, row in zip(q[6:], ref.dh):
            e_eq3 = max(e_eq3, np.max(np.abs(oracle.dh_matrix_eq3(theta, *row)
                                             - oracle.dh_matrix(theta, *row))))
        e_rot = max(e_rot, np.max(np.abs(attitude.rotation_matrix(q[3:6])
                                         - oracle.base_rotation(q[3:6]))))
        w_ref = body_rate_complex_step(q[3:6], qd[3:6])
        e_e = max(e_e, _rel(attitude.body_rate_matrix(q[3:6]) @ qd[3:6], w_ref))
        e_e_own = max(e_e_own, _rel(oracle.euler_rate_matrix(q[3:6]) @ qd[3:6], w_ref))
    return [
        Check("pinocchio frames (base, joints, DH 1..3, CoMs, EE) vs DH chain", e_pin, TOL_FRAME,
              unit="m", note="max abs entry"),
        Check("spacerobot.kinematics vs oracle DH chain", e_kin, TOL_FRAME, unit="m"),
        Check("end-effector position (dynamics, kinematics)", e_ee, TOL_FRAME, unit="m"),
        Check("Eq. 3 closed form = Rz Tz Tx Rx product", e_eq3, TOL_FRAME, unit="m"),
        Check("attitude.rotation_matrix = Rz(psi) Ry(theta) Rx(phi)", e_rot, TOL_FRAME,
              unit="abs"),
        Check("body_rate_matrix vs vee(R^T dR/dt) (complex step)", e_e, TOL_COMPLEX_STEP),
        Check("oracle E vs vee(R^T dR/dt) (complex step)", e_e_own, TOL_COMPLEX_STEP),
    ]


def body_rate_complex_step(euler, euler_rate) -> np.ndarray:
    """omega_body from omega^ = R^T dR/dt, dR/dt along eta + t eta_dot by complex step."""
    h = oracle.COMPLEX_STEP
    eta = np.asarray(euler, dtype=complex) + 1j * h * np.asarray(euler_rate)
    r_dot = oracle.base_rotation(eta).imag / h
    w_hat = oracle.base_rotation(np.asarray(euler, dtype=float)).T @ r_dot
    return np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])


# -- 4. generalized force of the base actuation ---------------------------------------------
def check_generalized_force(desc=None, n: int = 100) -> list[Check]:
    """Q = [f, E^T tau_body, tau_m] against pinocchio's RNEA with an external base wrench, and
    against virtual power Q . qd = f . v_CoM + tau_body . omega_body + tau_m . th_dot."""
    import pinocchio as pin
    desc = desc or robot.nominal()
    dyn = RobotDynamics(desc)
    model, data = dyn.model, dyn.data
    rng = np.random.default_rng(5)
    e_rnea = e_power = 0.0
    perm = dyn.model_order
    zero = np.zeros(dyn.nq)
    for q, qd in random_states(n, seed=9, desc=desc):
        u = rng.normal(scale=5.0, size=dyn.nq)
        qg = generalized_force(q, u)
        rot = oracle.base_rotation(q[3:6])
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        # base body hangs on joint 6 (roll), whose frame is the base body frame at the base CoM
        fext[6] = pin.Force(rot.T @ u[0:3], u[3:6])
        # rnea returns M qdd + b - J^T f_ext: with qd = qdd = 0 it is -J^T f_ext
        q_ext = -pin.rnea(model, data, q[perm], zero, zero, fext)[perm]
        e_rnea = max(e_rnea, _rel(qg[:6], q_ext[:6]))
        omega_body = oracle.euler_rate_matrix(q[3:6]) @ qd[3:6]
        power = u[0:3] @ qd[0:3] + u[3:6] @ omega_body + u[6:] @ qd[6:]
        e_power = max(e_power, abs(qg @ qd - power) / (np.abs(u).max() * np.abs(qd).max()))
    return [Check("Q[0:6] vs pinocchio rnea with base wrench", e_rnea, TOL_EXACT),
            Check("virtual power Q.qd = f.v + tau.omega_b + tau_m.thd", e_power, TOL_EXACT)]


# -- 5. free flight through the plant FMU -----------------------------------------------------
def run_free_flight_fmu(fmu_path, stop_time: float = FREE_FLIGHT_TIME, qd0=FREE_FLIGHT_QD0):
    """Run the plant FMU with zero inputs from Q_START with rates qd0; return fmpy's result."""
    import fmpy
    unzipdir = fmpy.extract(str(fmu_path), unzipdir=tempfile.mkdtemp(prefix="plant_fmu_"))
    start = {f"qd0.{n}": float(v) for n, v in zip(config.COORDINATES, qd0)}
    outputs = ([f"q.{n}" for n in config.COORDINATES] + [f"qd.{n}" for n in config.COORDINATES]
               + [f"momentum.{a}" for a in "xyz"] + [f"angular_momentum.{a}" for a in "xyz"]
               + ["kinetic_energy"])
    return fmpy.simulate_fmu(unzipdir, stop_time=stop_time, output_interval=1e-3,
                             start_values=start, output=outputs)


def check_free_flight(result, desc=None, ref=None) -> list[Check]:
    """Conservation of p, L (about the system CoM) and T; straight-line uniform CoM motion."""
    desc, ref = _pair(desc, ref)
    t = result["time"]
    q = np.stack([result[f"q.{n}"] for n in config.COORDINATES], axis=1)
    qd = np.stack([result[f"qd.{n}"] for n in config.COORDINATES], axis=1)
    p = np.stack([result[f"momentum.{a}"] for a in "xyz"], axis=1)
    ang = np.stack([result[f"angular_momentum.{a}"] for a in "xyz"], axis=1)
    ke = result["kinetic_energy"]

    def drift(v):
        v = np.atleast_2d(v.T).T
        return float(np.max(np.abs(v - v[0])) / np.max(np.abs(v[0])))

    com = np.array([oracle.center_of_mass(ref, qi) for qi in q])
    v_com = p[0] / desc.total_mass
    line = com[0] + np.outer(t - t[0], v_com)
    e_line = float(np.max(np.abs(com - line)) / (np.max(np.abs(v_com)) * (t[-1] - t[0])))
    # the FMU's diagnostic outputs against the oracle at the start and the end
    e_diag = 0.0
    for k in (0, len(t) - 1):
        lin, angular, _ = oracle.momenta(ref, q[k], qd[k])
        e_diag = max(e_diag, _rel(p[k], lin), _rel(ang[k], angular),
                     abs(ke[k] - oracle.kinetic_energy(ref, q[k], qd[k])) / ke[k])
    span = f"{t[-1] - t[0]:g} s"
    return [Check("free flight: linear momentum drift", drift(p), TOL_FREE_FLIGHT, note=span),
            Check("free flight: angular momentum (about CoM) drift", drift(ang),
                  TOL_FREE_FLIGHT, note=span),
            Check("free flight: kinetic energy drift", drift(ke), TOL_FREE_FLIGHT, note=span),
            Check("free flight: CoM off straight uniform line", e_line, TOL_FREE_FLIGHT,
                  note="/ (|v_com| t_end)"),
            Check("FMU p, L, T outputs vs oracle", e_diag, TOL_EXACT, note="t = 0 and t_end")]


# -- 6. power balance ------------------------------------------------------------------------
def smooth_actuation(t: float) -> np.ndarray:
    """Arbitrary smooth physical actuation (N, N m): sums of sines on all 9 channels."""
    amp = np.array([2.0, -1.5, 1.0, 1.2, -0.8, 1.0, 0.6, -0.5, 0.4])
    omega = np.array([0.7, 1.1, 0.5, 0.9, 1.3, 0.6, 1.7, 0.8, 1.2])
    return amp * np.sin(omega * t + np.arange(9) * 0.4)


def _energy_rhs(t, x, u, dyn):
    """[q, qd, W] with W' = qd . Q(q, u): the generalized power of the actuation."""
    n = dyn.nq
    xdot = plant_rhs(t, x[:2 * n], u, dyn)
    return np.concatenate((xdot, [x[n:2 * n] @ generalized_force(x[:n], u)]))


def power_balance_error(max_step: float, desc=None, stop_time: float = 5.0,
                        comm_step: float = 0.01) -> tuple[float, float]:
    """Integrate 5 s under smooth_actuation (held per 10 ms communication step, as the plant FMU
    holds its inputs); return (|T(t_end) - T(0) - W(t_end)| / max|W|, max|W|)."""
    dyn = RobotDynamics(desc or robot.nominal())
    x = np.concatenate((config.Q_START, 0.5 * FREE_FLIGHT_QD0, [0.0]))
    ke0 = dyn.kinetic_energy(x[:9], x[9:18])
    w_max = 0.0
    steps = int(round(stop_time / comm_step))
    for k in range(steps):
        t = k * comm_step
        x = integrate(_energy_rhs, t, x, smooth_actuation(t), comm_step, max_step, dyn)
        w_max = max(w_max, abs(x[-1]))
    err = abs(dyn.kinetic_energy(x[:9], x[9:18]) - ke0 - x[-1])
    return err / w_max, w_max


def check_power_balance(desc=None) -> list[Check]:
    """At the plant's default max_step (1 ms) the balance holds to rounding; the order of the
    residual is measured at coarse steps (25 and 12.5 ms, 50 ms hold) where it is far above
    rounding: RK4 predicts a ratio of 16."""
    e1, w = power_balance_error(1e-3, desc)
    coarse = [power_balance_error(h, desc, comm_step=0.05)[0] for h in (0.025, 0.0125)]
    return [Check("power balance: dT = int qd.Q dt (h = 1 ms)", e1, TOL_POWER,
                  note=f"5 s, max|W| = {w:.3g} J"),
            Check("power balance residual ratio h = 25 / 12.5 ms", coarse[0] / coarse[1],
                  RK4_ORDER_RATIO, unit="ratio",
                  note=f"residuals {coarse[0]:.2e}, {coarse[1]:.2e}")]


# -- 7. integrator convergence ---------------------------------------------------------------
def convergence_errors(steps=(0.04, 0.02, 0.01), desc=None, stop_time: float = 2.0):
    """Max state error at stop_time of integrate() with each max_step against DOP853
    (rtol = atol = 1e-13), free flight from Q_START with FREE_FLIGHT_QD0 * 4 (fast, so that the
    RK4 error is far above the reference's)."""
    from scipy.integrate import solve_ivp
    dyn = RobotDynamics(desc or robot.nominal())
    x0 = np.concatenate((config.Q_START, 4 * FREE_FLIGHT_QD0))
    u = smooth_actuation(0.0)
    ref = solve_ivp(lambda t, x: plant_rhs(t, x, u, dyn), (0.0, stop_time), x0,
                    method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    return [float(np.max(np.abs(integrate(plant_rhs, 0.0, x0, u, stop_time, h, dyn) - ref)))
            for h in steps]


def check_convergence(desc=None) -> list[Check]:
    steps = (0.02, 0.01, 0.005)
    errs = convergence_errors(steps, desc)
    out = [Check(f"RK4 error ratio max_step {a:g} / {b:g}", ea / eb, RK4_ORDER_RATIO,
                 unit="ratio", note=f"errors {ea:.2e}, {eb:.2e}")
           for a, b, ea, eb in zip(steps, steps[1:], errs, errs[1:])]
    return out


# -- 8. the controller's law against an independent implementation ---------------------------
def check_controller_model(n: int = 20) -> list[Check]:
    """The control law, built as the Controller FMU builds it from its parameters, against
    ``references.control_law`` (Eq. 20-26 with the oracle's H and C qd of the robot file):
    once with the nominal model and once with the parametric-change model set as the
    controller's ``model.*`` (the law must follow its model, not the nominal robot)."""
    rng = np.random.default_rng(13)
    defaults = config.ControllerConfig().to_parameters()
    nominal_ref = oracle.load()
    changed_ref = oracle.parametric_change(nominal_ref)
    models = {"nominal": nominal_ref, "parametric": changed_ref}
    errors = dict.fromkeys(models, 0.0)
    change = 0.0
    for q, qd in random_states(n, seed=17):
        q_des, qd_des = q + rng.normal(scale=0.1, size=9), qd + rng.normal(scale=0.1, size=9)
        qdd_des, e_int = rng.normal(size=9), rng.normal(scale=0.1, size=9)
        outputs = {}
        for name, ref in models.items():
            params = {**defaults, **oracle.to_parameters(ref, prefix="model.")}
            c = config.ControllerConfig.from_parameters(params)
            law = c.law()
            u, _ = law.output(q, qd, q_des, qd_des, qdd_des, e_int)
            expected, _ = references.control_law(ref, q, qd, q_des, qd_des, qdd_des, e_int)
            errors[name] = max(errors[name], _rel(u, expected))
            outputs[name] = u
        change = max(change, _rel(outputs["parametric"], outputs["nominal"]))
    return [Check("controller u = independent law (model = robot.toml)", errors["nominal"],
                  TOL_EXACT, note=f"{n} random states"),
            Check("controller u = independent law (model = parametric change)",
                  errors["parametric"], TOL_EXACT, note="model.* parameters"),
            Check("controller u changes with its model (parametric vs nominal)", change,
                  (1e-3, np.inf), unit="rel", note="the law uses its model.*")]


# -- figure ----------------------------------------------------------------------------------
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")


def draw_robot(paths, desc=None):
    """Draw the robot at Q_START and Q_END (base box, links, CoMs, frames); save to paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    desc = desc or robot.nominal()
    fig = plt.figure(figsize=(13, 6.5))
    for k, (label, q) in enumerate((("start Q_START", config.Q_START),
                                    ("end Q_END", config.Q_END))):
        _draw_pose(fig.add_subplot(1, 2, k + 1, projection="3d"), desc, label, q)
    fig.legend(handles=_legend_handles(), loc="lower center", ncol=4, fontsize=9, frameon=False)
    fig.suptitle("Free-flying space robot: base frame and DH frames F0..F3 "
                 "(F0 = mount of joint 1, F3 origin = end effector)")
    fig.subplots_adjust(left=0.0, right=1.0, top=0.86, bottom=0.12, wspace=0.02)
    for path in paths:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=130)
    plt.close(fig)


def _draw_pose(ax, desc, label: str, q) -> None:
    """The robot at ``q`` on the 3D axes ``ax``: base box, links along their DH paths, joints,
    CoMs and frames, in a cube that holds them all, titled with ``q``."""
    half = 0.5  # base drawn as a 1 m cube (mount at +0.5 m on z: its top face)
    corners = np.array([[sx, sy, sz] for sx in (-half, half) for sy in (-half, half)
                        for sz in (-half, half)])
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8)
             if np.sum(np.abs(corners[a] - corners[b]) > 0) == 1]
    f = kinematics.frame_transforms(desc, q)
    coms = kinematics.link_com_positions(desc, q)
    box = (f[0][:3, :3] @ corners.T).T + f[0][:3, 3]
    for a, b in edges:
        ax.plot(*box[[a, b]].T, color="0.55", lw=1)
    joints = np.array([t[:3, 3] for t in f[1:]])
    ax.plot(*np.vstack([f[0][:3, 3], joints[0]]).T, color="0.3", lw=2, ls="--")
    # each link along its DH path: d_i along z_{i-1}, then l_i along x_i
    path = [joints[0]]
    for i, link in enumerate(desc.links):
        path += [f[i + 1][:3, 3] + link.dh.d * f[i + 1][:3, 2], f[i + 2][:3, 3]]
    ax.plot(*np.array(path).T, color="k", lw=3)
    ax.scatter(*joints.T, color="k", s=18, depthshade=False)
    ax.scatter(*coms[1:].T, color="tab:orange", s=40, depthshade=False, zorder=5)
    ax.scatter(*coms[:1].T, color="tab:purple", s=50, marker="s", depthshade=False)
    names = ["base", "0", "1", "2", "3 (EE)"]
    for t, name in zip(f, names):
        scale = 0.35 if name == "base" else 0.25
        for j in range(3):
            ax.quiver(*t[:3, 3], *(scale * t[:3, j]), color=AXIS_COLORS[j], lw=1.5,
                      arrow_length_ratio=0.2)
        ax.text(*(t[:3, 3] + 0.06), name if name == "base" else f"F{name}", fontsize=8)
    pts = np.vstack([box, joints])
    centre = (pts.max(0) + pts.min(0)) / 2
    r = (pts.max(0) - pts.min(0)).max() / 2 + 0.2
    ax.set_xlim(centre[0] - r, centre[0] + r)
    ax.set_ylim(centre[1] - r, centre[1] + r)
    ax.set_zlim(centre[2] - r, centre[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    deg = np.degrees(q[3:])
    ax.set_title(f"{label}\nbase ({q[0]:.2f}, {q[1]:.2f}, {q[2]:.2f}) m, "
                 f"Euler ({deg[0]:.0f}, {deg[1]:.0f}, {deg[2]:.0f}) deg,\n"
                 f"joints ({deg[3]:.0f}, {deg[4]:.0f}, {deg[5]:.0f}) deg", fontsize=9)
    ax.view_init(elev=22, azim=-60)


def _legend_handles() -> list:
    from matplotlib.lines import Line2D
    return [Line2D([], [], color="0.55", label="base (drawn as 1 m cube)"),
            Line2D([], [], color="0.3", ls="--", lw=2, label="base CoM to mount (b0 = 0.5 m)"),
            Line2D([], [], color="k", lw=3, marker="o", label="links along DH path (d, then l)"),
            Line2D([], [], color="tab:purple", marker="s", ls="", label="base CoM"),
            Line2D([], [], color="tab:orange", marker="o", ls="", label="link CoMs"),
            *(Line2D([], [], color=c, label=f"frame {a} axis")
              for c, a in zip(AXIS_COLORS, "xyz"))]


# -- runner ----------------------------------------------------------------------------------
def run_checks(fmu: bool = True) -> list[Check]:
    checks: list[Check] = []
    checks += check_lagrangian()
    checks += check_round_trip()
    checks += check_kinematics()
    checks += check_generalized_force()
    if fmu:
        from fmus import build as build_fmus
        with tempfile.TemporaryDirectory(prefix="validate_") as tmp:
            path = build_fmus.build_fmu("Plant", Path(tmp))
            checks += check_free_flight(run_free_flight_fmu(path))
    checks += check_power_balance()
    checks += check_convergence()
    checks += check_controller_model()
    return checks


def format_table(checks: list[Check]) -> str:
    width = max(len(c.name) for c in checks)
    lines = [f"{'check':<{width}}  {'measured':>10}  {'unit':<5}  {'tolerance':<14}  result  note",
             "-" * (width + 60)]
    for c in checks:
        lines.append(f"{c.name:<{width}}  {c.measured:>10.3e}  {c.unit:<5}  "
                     f"{c.tolerance_text():<14}  {'pass' if c.passed else 'FAIL':<6}  {c.note}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="also write the table and figure here")
    parser.add_argument("--no-fmu", action="store_true", help="skip the plant-FMU free flight")
    parser.add_argument("--no-figure", action="store_true", help="do not draw the figure")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    checks = run_checks(fmu=not args.no_fmu)
    table = format_table(checks)
    print(table)
    failed = [c for c in checks if not c.passed]
    print(f"\n{len(checks) - len(failed)}/{len(checks)} checks passed "
          f"in {time.perf_counter() - start:.1f} s")
    if not args.no_figure:
        paths = [FIGURE] + ([args.out / FIGURE.name] if args.out else [])
        draw_robot(paths)
        print("figure: " + ", ".join(map(str, paths)))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "validation.txt").write_text(table + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
