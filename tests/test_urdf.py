"""Any URDF arm on the free-flying base: pinocchio's parser, the same FMUs, the same checks.

Robots: the paper's own arm written as URDF (spacerobot/data/paper_arm.urdf), and two arms of
the PyPI package example-robot-data, UR5 (6 revolute joints) and Panda (7 revolute joints,
the two prismatic fingers locked at 0 with ``fixed_joints``), each mounted on the paper's base.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from spacerobot import robot, variants, urdf
from spacerobot.dynamics import RobotDynamics
from spacerobot.parameters import ParameterError
from study.example import erd_robot_file, erd_robots

ROOT = Path(__file__).resolve().parent.parent
PAPER_ARM = ROOT / "spacerobot" / "data" / "paper_arm.toml"


ERD = erd_robots()
needs_erd = pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed "
                               "(pip install '.[test]')")


def robot_file(folder: Path, name: str) -> Path:
    return erd_robot_file(folder, name, tf=2.0)


def test_paper_arm_as_urdf_has_the_dh_models_mechanics():
    """H, C qd and the end effector of the URDF arm equal the DH-built model's. Measured 3e-14
    (H, C qd, entries up to ~150) and 4e-16 m; asserted 1e-12 (the issue's bound)."""
    dh, ur = RobotDynamics(robot.nominal()), RobotDynamics(robot.load(PAPER_ARM))
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, qd = rng.uniform(-1.2, 1.2, 9), rng.uniform(-1, 1, 9)
        np.testing.assert_allclose(ur.mass_matrix(q), dh.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(ur.bias_forces(q, qd), dh.bias_forces(q, qd), rtol=0, atol=1e-12)
        np.testing.assert_allclose(ur.end_effector_position(q), dh.end_effector_position(q),
                                   rtol=0, atol=1e-12)
    assert variants.of_robot(robot.load(PAPER_ARM)) == variants.PAPER_VARIANTS


@needs_erd
@pytest.mark.parametrize("name, nq", [("ur5", 12), ("panda", 13)])
def test_example_robot_data_arms_load_with_their_joints_and_limits(tmp_path, name, nq):
    desc = robot.load(robot_file(tmp_path, name))
    dyn = RobotDynamics(desc)
    assert dyn.nq == nq == 6 + desc.n_joints
    assert all(np.isfinite(dyn.lower)) and all(dyn.lower < dyn.upper)
    q = np.zeros(nq)
    q[6:] = (dyn.lower + dyn.upper) / 2
    assert dyn.limit_violations(q) == []
    q[6] = dyn.upper[0] + 0.1
    assert dyn.limit_violations(q) == [6]


def test_unsupported_joints_are_refused(tmp_path):
    text = (ROOT / "spacerobot" / "data" / "paper_arm.urdf").read_text()
    mimic = text.replace('<joint name="th2" type="revolute">',
                         '<joint name="th2" type="revolute">\n    <mimic joint="th1"/>')
    (tmp_path / "mimic.urdf").write_text(mimic)
    with pytest.raises(ParameterError, match="joint 'th2' is a mimic joint"):
        urdf.read_arm(tmp_path / "mimic.urdf")
    floating = text.replace('<joint name="th1" type="revolute">', '<joint name="th1" type="floating">')
    (tmp_path / "floating.urdf").write_text(floating)
    with pytest.raises(ParameterError, match="th1.*not supported"):
        urdf.read_arm(tmp_path / "floating.urdf")


def test_continuous_joint_is_one_angle(tmp_path):
    text = (ROOT / "spacerobot" / "data" / "paper_arm.urdf").read_text()
    (tmp_path / "c.urdf").write_text(text.replace('<joint name="th3" type="revolute">',
                                                  '<joint name="th3" type="continuous">'))
    arm, _ = urdf.read_arm(tmp_path / "c.urdf")
    assert [j.kind for j in arm.joints] == ["revolute", "revolute", "continuous"]
    assert arm.joints[2].lower == -np.inf


@pytest.mark.fmu
@needs_erd
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_urdf_arm_fmus_validate_conserve_and_track(tmp_path, name):
    """Build the FMUs for the arm, validate them, check free-flight conservation (Plant FMU
    alone) and an FSMC closed loop through the master (base held, joints 0 -> 0.5 rad in 2 s)."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    import cosim
    from fmus import build as build_fmus
    from campaigns.metrics import itae
    from spacerobot.simulation import simulate

    path = robot_file(tmp_path, name)
    out = tmp_path / "build"
    assert build_fmus.main(["--out", str(out), "--robot", str(path)]) == 0
    for fmu in build_fmus.FMUS:
        assert validate_fmu(str(out / f"{fmu}.fmu")) == [], fmu
    desc = robot.load(path)
    coords = [c.name for c in desc.coordinates()]
    rates = {f"qd0.{c}": 0.02 * (k + 1) * (-1) ** k for k, c in enumerate(coords)}
    res = simulate_fmu(str(out / "Plant.fmu"), stop_time=1.0, output_interval=1e-3,
                       start_values=rates, output=["momentum.x", "momentum.y", "momentum.z",
                                                   "angular_momentum.x", "angular_momentum.y",
                                                   "angular_momentum.z", "kinetic_energy"])
    for col in res.dtype.names[1:]:
        v = res[col]
        assert np.max(np.abs(v - v[0])) <= 1e-9 * max(np.max(np.abs(v)), 1e-12), col
    result = cosim.simulate(out / "SpaceRobot.ssp", variant="fsmc", stop=4.0)
    ref = simulate(variants.closed_loop("fsmc", desc=desc), stop=4.0, step=1e-3)
    np.testing.assert_array_equal(result[f"Plant.q.{coords[-1]}"], ref["q"][:, -1])
    error = np.column_stack([result[f"Trajectory.q_des.{c}"] - result[f"Plant.q.{c}"]
                             for c in coords])
    assert np.max(np.abs(error[-1])) < 1e-3  # settled 2 s after the manoeuvre
    assert np.all(np.isfinite(itae(result["time"], error)))


@pytest.mark.fmu
@needs_erd
def test_bring_your_own_robot_example_writes_a_report(tmp_path):
    from study import example

    assert example.main(["--robot", "ur5", "--stop", "1.0", "--tf", "0.5",
                         "--out", str(tmp_path)]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "| fsmc |" in report and "| smc |" in report and "shoulder_pan_joint" in report
    assert (tmp_path / "joints.png").stat().st_size > 10_000
    # the viewers, with the UR5's 7 visual meshes (links with a <visual> mesh in its URDF)
    assert "the robot's 7 visual meshes" in report and "](motion-nominal.gif)" in report
    assert (tmp_path / "motion-nominal.gif").stat().st_size > 10_000
    assert (tmp_path / "viewer-nominal.html").stat().st_size > 500_000


@pytest.mark.fmu
def test_paper_arm_urdf_fmus_give_the_paper_cases(tmp_path):
    """The URDF paper arm's FMUs run the paper's six cases like the DH FMUs: states equal to
    1e-12 over 2 s (the models agree to 3e-14) and the same ITAE to 1e-9 relative."""
    import cosim
    from fmus import build as build_fmus
    from campaigns.metrics import itae

    dh, ur = tmp_path / "dh", tmp_path / "urdf"
    assert build_fmus.main(["--out", str(dh)]) == 0
    assert build_fmus.main(["--out", str(ur), "--robot", str(PAPER_ARM)]) == 0
    coords = [c.name for c in robot.nominal().coordinates()]
    for case in variants.PAPER_VARIANTS:
        a = cosim.simulate(dh / "SpaceRobot.ssp", variant=case, stop=2.0)
        b = cosim.simulate(ur / "SpaceRobot.ssp", variant=case, stop=2.0)
        qa = np.column_stack([a[f"Plant.q.{c}"] for c in coords])
        qb = np.column_stack([b[f"Plant.q.{c}"] for c in coords])
        np.testing.assert_allclose(qb, qa, rtol=0, atol=1e-12, err_msg=case)
        ea = np.column_stack([a[f"Trajectory.q_des.{c}"] for c in coords]) - qa
        eb = np.column_stack([b[f"Trajectory.q_des.{c}"] for c in coords]) - qb
        np.testing.assert_allclose(itae(b["time"], eb), itae(a["time"], ea), rtol=1e-9,
                                   err_msg=case)


@needs_erd
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_urdf_arm_physics_checks(tmp_path, name):
    """The checks of docs/validation.md on the URDF arms: H symmetric positive definite,
    forward/inverse dynamics round trip (1e-9 relative; measured ~1e-14), and the power balance
    T(t) - T(0) = int Q . qd dt over 1 s of RK4 under constant actuation (1e-8 relative to the
    work; RK4 at 1 ms gives ~1e-12)."""
    from spacerobot.dynamics import generalized_force
    from spacerobot.integrator import integrate, plant_rhs

    desc = robot.load(robot_file(tmp_path, name))
    dyn = RobotDynamics(desc)
    rng = np.random.default_rng(5)
    mid = (dyn.lower + dyn.upper) / 2
    for _ in range(30):
        q = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-1.2, 1.2, 3),
                            mid + 0.3 * rng.uniform(-1, 1, desc.n_joints)])
        qd = rng.normal(size=dyn.nq)
        h = dyn.mass_matrix(q)
        assert np.array_equal(h, h.T) and np.linalg.eigvalsh(h)[0] > 0
        force = rng.normal(size=dyn.nq)
        qdd = dyn.forward_dynamics(q, qd, force)
        back = dyn.inverse_dynamics(q, qd, qdd)
        assert np.max(np.abs(back - force)) <= 1e-9 * max(1.0, np.max(np.abs(force)))

    def with_work(t, x, u, d):
        n = d.nq
        dx = np.empty_like(x)
        dx[:2 * n] = plant_rhs(t, x[:2 * n], u, d)
        dx[2 * n] = generalized_force(x[:n], u) @ x[n:2 * n]
        return dx

    n = dyn.nq
    x = np.concatenate([np.zeros(6), mid, 0.2 * rng.normal(size=n), [0.0]])
    u = 0.5 * rng.normal(size=n)
    t0 = dyn.kinetic_energy(x[:n], x[n:2 * n])
    for k in range(100):
        x = integrate(with_work, 0.01 * k, x, u, 0.01, 1e-3, dyn)
    work = x[2 * n]
    balance = dyn.kinetic_energy(x[:n], x[n:2 * n]) - t0 - work
    assert abs(work) > 1e-3 and abs(balance) <= 1e-8 * abs(work)
