"""Any URDF arm on the free-flying base: pinocchio's parser, the same FMUs, the same checks.

Robots: the paper's own arm written as URDF (spacerobot/data/paper_arm.urdf), and two arms of
the PyPI package example-robot-data, UR5 (6 revolute joints) and Panda (7 revolute joints,
the two prismatic fingers locked at 0 with ``fixed_joints``), each mounted on the paper's base.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from spacerobot import robot, scenarios, urdf
from spacerobot.dynamics import RobotDynamics
from spacerobot.parameters import ParameterError

ROOT = Path(__file__).resolve().parent.parent
PAPER_ARM = ROOT / "spacerobot" / "data" / "paper_arm.toml"


def _erd_robots() -> Path | None:
    try:
        import example_robot_data  # noqa: F401  (the package only ships files)
    except ImportError:
        pass
    import pinocchio
    prefix = Path(pinocchio.__file__).resolve()
    for parent in prefix.parents:
        candidate = parent / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    return None


ERD = _erd_robots()
needs_erd = pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed "
                               "(pip install '.[test]')")

ARMS = {  # name -> (urdf below example-robot-data/robots, end effector, locked joints)
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0", ()),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp",
              ("panda_finger_joint1", "panda_finger_joint2")),
}


def robot_file(folder: Path, name: str, tf: float = 2.0) -> Path:
    """A robot file mounting example-robot-data's ``name`` on the paper's base."""
    rel, ee, fixed = ARMS[name]
    path = folder / f"{name}.toml"
    path.write_text(f'''[base]
mass = 100.0
inertia = [30.0, 30.0, 30.0]
mount = [0.0, 0.0, 0.5]

[arm]
urdf = "{ERD / rel}"
end_effector = "{ee}"
fixed_joints = {list(fixed)!r}

[task.trajectory]
tf = {tf!r}
'''.replace("'", '"'))
    return path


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
    assert scenarios.cases(robot.load(PAPER_ARM)) == scenarios.CASES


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
    from spacerobot.metrics import itae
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
    ref = simulate(scenarios.scenario("fsmc", desc=desc), stop=4.0, step=1e-3)
    np.testing.assert_array_equal(result[f"Plant.q.{coords[-1]}"], ref["q"][:, -1])
    error = np.column_stack([result[f"Trajectory.q_des.{c}"] - result[f"Plant.q.{c}"]
                             for c in coords])
    assert np.max(np.abs(error[-1])) < 1e-3  # settled 2 s after the manoeuvre
    assert np.all(np.isfinite(itae(result["time"], error)))
