"""Textbook special cases with closed-form answers, run through the Plant FMU (fmpy).

1. The whole robot under a constant force through the base CoM: the system CoM moves as a
   point mass, com(t) = com(0) + F t^2 / (2 m_total), however the arm swings.
2. Torque-free motion: the angular momentum about the system CoM and the kinetic energy,
   recomputed by the oracle from the FMU's states, stay constant.
3. A one-link arm on a free base, planar: joint 1 at the base CoM about the base z axis, link 1's
   CoM at a distance a from it, links 2 and 3 reduced to balanced rotors on the same axis (CoM on
   the axis, no joint torque: they keep their inertial orientation and act as point masses at
   the base CoM). With the system at rest, a joint torque tau gives the two-body closed form
       I_b psi'' = -tau,   J phi'' = tau,   phi = psi + th1,   J = I_l + mu a^2,
       mu = M m1 / (M + m1), M = m0 + m2 + m3,
   so psi = -tau t^2 / (2 I_b), th1 = tau t^2 / 2 (1/J + 1/I_b), th2 = -phi, th3 = 0, and the
   base CoM circles the fixed system CoM: (x, y) = m1 a / m_tot (1 - cos phi, -sin phi).
   A base torque tau_z instead keeps the link's inertial orientation (phi = 0): psi =
   tau_z t^2 / (2 I_b) = -th1, and the angular momentum grows as tau_z t.

Tolerance 1e-11 relative to the largest value of each signal: the FMU integrates with RK4 at
1 ms, and on these smooth motions the measured errors are 2e-15 .. 1.5e-14 (CoM 5e-15, L 2e-15,
planar psi, th1, th2, x 2e-15 .. 1.5e-14): rounding only, so 1e-11 leaves three orders for
another libm or BLAS, while any modelling slip (an axis, a mass, a lever arm) gives >= 1e-4.
"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

from verification import lagrangian_oracle as oracle
from verification import references

pytestmark = pytest.mark.fmu
COORDS = ("x", "y", "z", "phi", "theta", "psi", "th1", "th2", "th3")
CHANNELS = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z",
            "tau1", "tau2", "tau3")
TOL = 1e-11


def run_plant(fmu_dir, robot, q0, qd0, u, stop, interval=1e-2):
    """Plant FMU with parameters of ``robot``, initial state and constant input u; returns
    (time, q, qd) sampled every ``interval`` s (communication step 1 ms)."""
    start = {**oracle.to_parameters(robot),
             **{f"q0.{c}": float(v) for c, v in zip(COORDS, q0)},
             **{f"qd0.{c}": float(v) for c, v in zip(COORDS, qd0)}}
    row = (*u, *np.zeros(9))                                  # u, then d = 0
    signal = np.array([(0.0, *row), (stop, *row)],
                      dtype=[("time", float)] + [(f"{g}.{c}", float) for g in "ud"
                                                 for c in CHANNELS])
    r = simulate_fmu(str(fmu_dir / "Plant.fmu"), stop_time=stop, step_size=1e-3,
                     output_interval=1e-3, start_values=start, input=signal,
                     output=[f"q.{c}" for c in COORDS] + [f"qd.{c}" for c in COORDS])
    every = int(round(interval / 1e-3))
    t = r["time"][::every]
    q = np.column_stack([r[f"q.{c}"] for c in COORDS])[::every]
    qd = np.column_stack([r[f"qd.{c}"] for c in COORDS])[::every]
    return t, q, qd


def _rel(got, expected):
    return float(np.max(np.abs(got - expected)) / max(np.max(np.abs(expected)), 1e-300))


def test_constant_force_moves_the_system_com_as_a_point_mass(fmu_dir):
    robot = oracle.load()
    force = np.array([12.8, -6.4, 3.2])                        # N, inertial, through base CoM
    t, q, _ = run_plant(fmu_dir, robot, references.PAPER_START, np.zeros(9),
                        np.concatenate((force, np.zeros(6))), stop=2.0)
    com = np.array([oracle.center_of_mass(robot, qk) for qk in q])
    expected = com[0] + np.outer(t**2, force) / (2 * robot.total_mass)
    assert _rel(com - com[0], expected - com[0]) <= TOL
    assert np.max(np.abs(q[-1, 6:] - q[0, 6:])) > 1e-3         # the arm did swing


def test_torque_free_motion_keeps_angular_momentum_and_energy(fmu_dir):
    robot = oracle.load()
    qd0 = np.array([0.05, -0.03, 0.02, 0.1, 0.02, 0.12, 0.3, -0.25, 0.4])
    _, q, qd = run_plant(fmu_dir, robot, references.PAPER_START, qd0, np.zeros(9), stop=5.0,
                         interval=0.5)
    lin0, ang0, _ = oracle.momenta(robot, q[0], qd[0])
    ke0 = oracle.kinetic_energy(robot, q[0], qd[0])
    for qk, qdk in zip(q[1:], qd[1:]):
        lin, ang, _ = oracle.momenta(robot, qk, qdk)
        assert _rel(ang, ang0) <= TOL and _rel(lin, lin0) <= TOL
        assert abs(oracle.kinetic_energy(robot, qk, qdk) - ke0) <= TOL * ke0
    assert np.max(np.abs(q[-1, 6:] - q[0, 6:])) > 0.5          # joints turned by > 0.5 rad


# -- 3. one-link arm on a free base -----------------------------------------------------------
M0, IB = 100.0, 30.0          # base mass (kg), Izz (kg m^2)
M1, A, IL = 8.0, 0.5, 0.3     # link 1 mass, CoM distance from the joint (m), Izz about its CoM
ROTOR = oracle.Body(1.0, (0.01, 0.01, 0.01))


def planar_robot() -> oracle.Robot:
    rotor = ROTOR
    return oracle.Robot(base=oracle.Body(M0, (30.0, 30.0, IB)), mount=(0.0, 0.0, 0.0),
                        links=(oracle.Body(M1, (0.1, 0.25, IL), com=(A, 0.0, 0.0)), rotor, rotor),
                        dh=((0.0, 0.0, 0.0),) * 3)


def planar_constants():
    m_base = M0 + 2 * ROTOR.mass                   # rotors ride at the base CoM
    mu = m_base * M1 / (m_base + M1)
    return mu, IL + mu * A**2, m_base + M1


def run_planar(fmu_dir, channel: str, value: float):
    """The planar robot from rest under one constant input channel for 2 s: (t, q, qd)."""
    u = np.zeros(9)
    u[CHANNELS.index(channel)] = value
    return run_plant(fmu_dir, planar_robot(), np.zeros(9), np.zeros(9), u, stop=2.0)


def test_one_link_arm_on_a_free_base_under_a_joint_torque(fmu_dir):
    tau = 0.5
    t, q, _ = run_planar(fmu_dir, "tau1", tau)
    _, j, m_tot = planar_constants()
    psi = -tau * t**2 / (2 * IB)
    th1 = tau * t**2 / 2 * (1 / j + 1 / IB)
    phi = psi + th1
    expected = {"psi": psi, "th1": th1, "th2": -phi,
                "x": M1 * A / m_tot * (1 - np.cos(phi)), "y": -M1 * A / m_tot * np.sin(phi)}
    for name, value in expected.items():
        assert _rel(q[:, COORDS.index(name)], value) <= TOL, name
    for name in ("z", "phi", "theta", "th3"):                 # stays planar, rotor 3 at rest
        assert np.max(np.abs(q[:, COORDS.index(name)])) <= 1e-12, name
    assert th1[-1] > 0.4                                        # a real swing: 0.5 rad


def test_one_link_arm_on_a_free_base_under_a_base_torque(fmu_dir):
    tau_z = 0.8
    robot = planar_robot()
    t, q, qd = run_planar(fmu_dir, "torque_z", tau_z)
    psi = tau_z * t**2 / (2 * IB)
    assert _rel(q[:, COORDS.index("psi")], psi) <= TOL
    assert _rel(q[:, COORDS.index("th1")], -psi) <= TOL        # the link keeps its orientation
    for name in ("x", "y", "th2", "th3"):
        assert np.max(np.abs(q[:, COORDS.index(name)])) <= 1e-12, name
    ang = np.array([oracle.momenta(robot, qk, qdk)[1] for qk, qdk in zip(q, qd)])
    assert _rel(ang[:, 2], tau_z * t) <= TOL
