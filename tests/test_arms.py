"""Several arms on one base: the robot file's ``[[arms]]``, the dual-arm presets, their FMUs.

Presets (spacerobot/data/): ``dual_paper.toml``, two copies of the paper's 3-link arm on the
base's +y and -y faces (nq = 12), and ``dual_ur5.toml``, two UR5 arms of example-robot-data
(nq = 18). Checked against physics computed without pinocchio (numpy DH kinematics and finite
differences), as FMUs (fmpy validation, the per-arm variables, free-flight conservation) and as
a system (the master on the built SSP equals the monolithic loop).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import cosim
from fmu_helpers import assert_free_flight_conserves
from fmus import build as build_fmus
from spacerobot import robot, urdf, variants
from spacerobot.attitude import rotation_matrix
from spacerobot.dynamics import RobotDynamics
from spacerobot.kinematics import base_transform, dh_transform
from spacerobot.parameters import ParameterError
from spacerobot.simulation import simulate

DATA = Path(robot.__file__).resolve().parent / "data"
DUAL_PAPER = DATA / "dual_paper.toml"
DUAL_UR5 = DATA / "dual_ur5.toml"
needs_erd = pytest.mark.skipif(not urdf.package_dirs(), reason="example-robot-data is not "
                               "installed (pip install '.[test]')")


# -- the description ----------------------------------------------------------------------------
def test_dual_presets_name_every_arm_apart():
    paper = robot.load(DUAL_PAPER)
    names = [c.name for c in paper.coordinates()]
    assert names[6:] == ["left.th1", "left.th2", "left.th3", "right.th1", "right.th2", "right.th3"]
    assert [c.name for c in paper.channels()][6:9] == ["left.tau1", "left.tau2", "left.tau3"]
    params = paper.to_parameters()
    assert params["left.mount_y"] == 0.5 and params["right.mount_y"] == -0.5
    assert "base.mount_x" not in params and "link6.mass" in params and "link7.mass" not in params
    # a one-arm robot keeps its names and parameters
    assert [c.name for c in robot.nominal().coordinates()][6:] == ["th1", "th2", "th3"]
    assert "base.mount_z" in robot.nominal().to_parameters()


@needs_erd
def test_dual_ur5_loads_two_ur5_arms_from_example_robot_data():
    desc = robot.load(DUAL_UR5)
    dyn = RobotDynamics(desc)
    assert dyn.nq == 18 and len(dyn.ee_frames) == 2
    assert [c.name for c in desc.coordinates()][6] == "left.shoulder_pan_joint"
    assert [c.name for c in desc.coordinates()][12] == "right.shoulder_pan_joint"
    assert np.all(np.isfinite(dyn.lower)) and dyn.lower.shape == (12,)


def _dh_arm_frames(desc, q):
    """Per arm, the inertial poses of DH frames 0 (the mount) .. n, in numpy only."""
    out, k = [], 6
    for arm, links, _ in desc.arm_links():
        mount = np.eye(4)
        mount[:3, :3] = np.array(arm.rotation)
        mount[:3, 3] = arm.mount
        frames = [base_transform(q) @ mount]
        for link in links:
            frames.append(frames[-1] @ dh_transform(q[k], link.dh))
            k += 1
        out.append(frames)
    return out


def _bodies(desc, q):
    """[(mass, inertia about the CoM in the body frame, R, CoM position)] of the base and every
    link, from numpy DH kinematics (no pinocchio)."""
    base = base_transform(q)
    bodies = [(desc.base.mass, desc.base.inertia_matrix(), base[:3, :3], base[:3, 3])]
    for (arm, links, _), frames in zip(desc.arm_links(), _dh_arm_frames(desc, q)):
        for link, frame in zip(links, frames[1:]):
            bodies.append((link.body.mass, link.body.inertia_matrix(), frame[:3, :3],
                           frame[:3, :3] @ np.asarray(link.com) + frame[:3, 3]))
    return bodies


def _kinetic_energy_by_differences(desc, q, qd, h=1e-6):
    """T = sum of 1/2 m v^2 + 1/2 w^T R I R^T w over the bodies, v and w by central
    differences of the numpy kinematics along qd."""
    plus, minus = _bodies(desc, q + h * qd), _bodies(desc, q - h * qd)
    energy = 0.0
    for (m, inertia, r, c), (_, _, r1, c1), (_, _, r0, c0) in zip(_bodies(desc, q), plus, minus):
        v = (c1 - c0) / (2 * h)
        w_skew = (r1 - r0) / (2 * h) @ r.T
        w = np.array([w_skew[2, 1], w_skew[0, 2], w_skew[1, 0]])
        energy += 0.5 * m * v @ v + 0.5 * w @ (r @ inertia @ r.T) @ w
    return energy


def test_dual_paper_mechanics_match_numpy_kinematics():
    """Pinocchio's kinetic energy and both end-effector states equal what numpy DH kinematics
    and central differences (h = 1e-6) give. Tolerances: the differences are accurate to
    ~h^2 * |q'''| ~ 1e-11 relative plus rounding / h ~ 1e-10; asserted 1e-8 relative."""
    desc = robot.load(DUAL_PAPER)
    dyn = RobotDynamics(desc)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, qd = rng.uniform(-1.0, 1.0, 12), rng.uniform(-1.0, 1.0, 12)
        t = dyn.kinetic_energy(q, qd)
        assert t == pytest.approx(_kinetic_energy_by_differences(desc, q, qd), rel=1e-8)
        assert t == pytest.approx(0.5 * qd @ dyn.mass_matrix(q) @ qd, rel=1e-12)
        h = 1e-6
        for k, frames in enumerate(_dh_arm_frames(desc, q)):
            state = dyn.end_effector_state(q, qd, k)
            np.testing.assert_allclose(state[:3], frames[-1][:3, 3], rtol=0, atol=1e-12)
            np.testing.assert_allclose(rotation_matrix(state[3:6]), frames[-1][:3, :3],
                                       rtol=0, atol=1e-12)
            ahead = _dh_arm_frames(desc, q + h * qd)[k][-1]
            behind = _dh_arm_frames(desc, q - h * qd)[k][-1]
            np.testing.assert_allclose(state[6:9], (ahead[:3, 3] - behind[:3, 3]) / (2 * h),
                                       rtol=0, atol=1e-8)
            w = (ahead[:3, :3] - behind[:3, :3]) / (2 * h) @ frames[-1][:3, :3].T
            np.testing.assert_allclose(state[9:], [w[2, 1], w[0, 2], w[1, 0]], rtol=0, atol=1e-8)


def test_one_arm_as_arms_equals_the_one_arm_robot(tmp_path):
    """The paper's robot written with one [[arms]] entry has the paper robot's mechanics exactly
    (same joints, placements and inertias: the same floating-point operations)."""
    text = (DATA / "robot.toml").read_text()
    body = text[text.index("[[links]]"):text.index("# Defaults of the four blocks")]
    (tmp_path / "one.toml").write_text(
        "[base]\nmass = 100.0\ninertia = [30.0, 30.0, 30.0]\n\n[[arms]]\nname = \"arm\"\n"
        "mount = [0.0, 0.0, 0.5]\n\n" + body.replace("[[links]]", "[[arms.links]]"))
    one, paper = RobotDynamics(robot.load(tmp_path / "one.toml")), RobotDynamics(robot.nominal())
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, qd = rng.uniform(-1, 1, 9), rng.uniform(-1, 1, 9)
        np.testing.assert_array_equal(one.mass_matrix(q), paper.mass_matrix(q))
        np.testing.assert_array_equal(one.bias_forces(q, qd), paper.bias_forces(q, qd))
        np.testing.assert_array_equal(one.end_effector_state(q, qd), paper.end_effector_state(q, qd))


# -- bad robot files: one message naming the file, the element and the reason ------------------
_ARM = 'name = "{name}"\nmount = [0.0, 0.5, 0.0]\n{extra}\n[[arms.links]]\nmass = {mass}\n' \
       'inertia = [{inertia}]\ncom = [-0.5, 0.0, 0.0]\ndh = {{ alpha = 0.0, l = 1.0, d = 0.0 }}\n'


def _two_arms(tmp_path, first="left", second="right", extra="", mass="10.0",
              inertia="0.008, 0.8, 0.8") -> Path:
    path = tmp_path / "bad.toml"
    path.write_text("[base]\nmass = 100.0\ninertia = [30.0, 30.0, 30.0]\n\n[[arms]]\n"
                    + _ARM.format(name=first, extra=extra, mass=mass, inertia=inertia)
                    + "\n[[arms]]\n" + _ARM.format(name=second, extra="", mass="10.0",
                                                  inertia="0.008, 0.8, 0.8"))
    return path


@pytest.mark.parametrize("spoil, message", [
    ({"extra": "rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]"},
     r"left.rotation: not a rotation \(max \|R R\^T - I\| = 3"),
    ({"extra": "rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]"},
     r"left.rotation: not a rotation .*det R = -1"),
    ({"second": "left"}, r"arms\[1\] \('left'\).name: two arms named 'left'"),
    ({"first": "2nd"}, r"arms\[0\] \('2nd'\).name: must be letters"),
    ({"mass": "0.0"}, r"link1.mass = 0.0: must be > 0 kg"),
    ({"mass": "-3.0"}, r"link1.mass = -3.0: must be > 0 kg"),
    ({"inertia": "1.0, 1.0, -1.0"}, r"link1.inertia = .* not positive definite"),
    ({"extra": "colour = 3"}, r"arms\[0\] \('left'\): unknown key 'colour'"),
    ({"extra": "rpy = [0.0, 0.0, 0.0]\nrotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]"},
     r"give rotation or rpy, not both"),
])
def test_bad_arms_are_refused_naming_file_element_and_reason(tmp_path, spoil, message):
    path = _two_arms(tmp_path, **spoil)
    with pytest.raises(ParameterError, match=message) as info:
        robot.load(path)
    assert str(info.value).startswith(f"{path}: ")


def test_an_arm_without_a_moving_joint_is_refused(tmp_path):
    text = (DATA / "paper_arm.urdf").read_text()
    for j in ("th1", "th2", "th3"):
        text = text.replace(f'<joint name="{j}" type="revolute">', f'<joint name="{j}" type="fixed">')
    (tmp_path / "rigid.urdf").write_text(text)
    path = tmp_path / "rigid.toml"
    path.write_text('[base]\nmass = 100.0\ninertia = [30.0, 30.0, 30.0]\n\n[[arms]]\n'
                    'name = "stiff"\nurdf = "rigid.urdf"\n')
    with pytest.raises(ParameterError, match=r"rigid.urdf: the arm has no moving joint"):
        robot.load(path)


def test_urdf_defects_are_refused_naming_the_element(tmp_path):
    text = (DATA / "paper_arm.urdf").read_text()
    robot_file = tmp_path / "arm.toml"
    robot_file.write_text('[base]\nmass = 100.0\ninertia = [30.0, 30.0, 30.0]\nmount = [0, 0, 0.5]'
                          '\n\n[arm]\nurdf = "arm.urdf"\n')
    # a zero mass in the URDF: the file and the joint whose body it is
    import re
    (tmp_path / "arm.urdf").write_text(re.sub(r'<mass value="[^"]*"', '<mass value="0.0"', text, count=2))
    with pytest.raises(ParameterError, match=r"arm.urdf: <link> of joint 'th1' \(\[arm\]\).mass = 0.0"):
        robot.load(robot_file)
    # a loop: a link that is the child of two joints
    loop = text.replace("</robot>", '<joint name="closing" type="revolute"><parent link="base_link"/>'
                        '<child link="link3"/><axis xyz="0 0 1"/>'
                        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    (tmp_path / "arm.urdf").write_text(loop)
    with pytest.raises(ParameterError, match=r"arm.urdf: link 'link3' is the child of joints "
                       r"'th3' and 'closing': a closed kinematic chain"):
        robot.load(robot_file)


def test_a_urdf_alone_is_the_arm_on_the_papers_base():
    desc = robot.load(DATA / "paper_arm.urdf")
    assert desc.base == robot.nominal().base and desc.mount == robot.nominal().mount
    q = np.linspace(-0.5, 0.5, 9)
    a, b = RobotDynamics(desc), RobotDynamics(robot.nominal())
    np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), rtol=0, atol=1e-12)


# -- the FMUs of a dual-arm robot ----------------------------------------------------------------
PRESETS = [pytest.param(DUAL_PAPER, id="dual-paper"),
           pytest.param(DUAL_UR5, id="dual-ur5", marks=needs_erd)]


@pytest.fixture(scope="module", params=PRESETS)
def built(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param.stem)
    assert build_fmus.main(["--out", str(out), "--robot", str(request.param)]) == 0
    return robot.load(request.param), out


@pytest.mark.fmu
def test_dual_arm_fmus_are_valid_with_outputs_per_arm(built):
    desc, out = built
    for name in build_fmus.FMUS:
        assert validate_fmu(str(out / f"{name}.fmu")) == [], name
    names = {v.name for v in read_model_description(str(out / "Plant.fmu")).modelVariables}
    for arm in ("left", "right"):
        for stem, comps in (("ee", "xyz"), ("ee_velocity", "xyz"), ("ee_angular_velocity", "xyz"),
                            ("ee_attitude", ("phi", "theta", "psi"))):
            assert {f"{stem}.{arm}.{c}" for c in comps} <= names
        assert {f"{arm}.mount_{a}" for a in "xyz"} <= names
    assert "ee.x" not in names


@pytest.mark.fmu
@pytest.mark.slow
def test_dual_arm_free_flight_conserves_momentum_and_energy(built):
    """No input, every coordinate moving, 10 s: momentum and energy drift <= 1e-9 relative
    (RK4 at 1 ms; measured ~1e-13 for the paper's robot over 2 s, docs/validation.md)."""
    desc, out = built
    assert_free_flight_conserves(out / "Plant.fmu", desc.coordinates(), stop=10.0)


@pytest.mark.fmu
def test_dual_arm_master_equals_the_monolithic_loop(built):
    """Both laws, 1 s: the master on the built SSP gives the monolithic loop's states and
    actuation bit for bit (same operations in the same order)."""
    desc, out = built
    for case in variants.of_robot(desc):
        result = cosim.simulate(out / "SpaceRobot.ssp", variant=case, stop=1.0, step=1e-3)
        ref = simulate(variants.closed_loop(case, desc=desc), stop=1.0, step=1e-3)
        for k, c in enumerate(desc.coordinates()):
            np.testing.assert_array_equal(result[f"Plant.q.{c.name}"], ref["q"][:, k])
        for k, c in enumerate(desc.channels()):
            np.testing.assert_array_equal(result[f"Controller.u.{c.name}"], ref["u"][:, k])


@pytest.mark.fmu
@pytest.mark.slow
def test_the_dual_arm_example_writes_its_report(tmp_path):
    """python -m study.example --robot dual-paper: both laws run, the report has the per-arm
    section (its numbers from the runs), both arms' end-effector paths, the GIF and the 3D page."""
    from study import example
    out = tmp_path / "dual"
    assert example.main(["--robot", "dual-paper", "--stop", "0.5", "--out", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "## Per arm" in text and "| fsmc | left |" in text and "| smc | right |" in text
    assert "before the manoeuvre ends" in text  # the short stop is said
    for name in ("arms.png", "joints.png", "motion-nominal.gif", "viewer-nominal.html"):
        assert (out / name).stat().st_size > 1000, name
