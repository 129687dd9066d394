"""Core functions against the oracle and closed forms, one function per test (fast, no FMU).

Written against the survivors of the first mutation run (docs/testing.md): the robot loader
(only ever run at import before), the project's own kinematics and attitude helpers (checked
only inside a shared fixture), the integrator with a time-dependent right-hand side (every
plant right-hand side is autonomous, so a wrong stage time went unseen), the quintic with
t0 != 0 (with t0 = 0 the t^2 coefficient is 0 and its column never mattered), the pitch
singularity crossing, the gain rules and the disturbance profile.
"""
from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from spacerobot import attitude, kinematics, robot
from spacerobot import config as cfg
from spacerobot.control import Gains
from spacerobot.dynamics import actuation, generalized_force
from spacerobot.fuzzy import FuzzyMap
from spacerobot.integrator import SimulationError, check_state, integrate, rk4_step
from spacerobot.trajectory import quintic, quintic_coefficients
from verification import lagrangian_oracle as oracle
from verification import references

ODD_ROBOT = """
[base]
mass = 50.0
inertia = [4.0, 5.0, 6.0]
products = [0.1, -0.2, 0.3]
mount = [0.1, -0.2, 0.3]

[[links]]
mass = 3.0
inertia = [0.3, 0.4, 0.5]
products = [0.01, 0.02, -0.03]
com = [0.1, 0.2, -0.3]
dh = { alpha = 0.7, l = 0.4, d = -0.2 }

[[links]]
mass = 2.0
inertia = [0.2, 0.25, 0.3]
com = [-0.2, 0.05, 0.1]
dh = { alpha = -1.1, l = 0.6, d = 0.15 }
"""


def _states(n, seed, nq=9):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.uniform(-np.pi, np.pi, nq)
        q[:3] = rng.uniform(-1, 1, 3)
        q[4] = rng.uniform(-1.3, 1.3)
        yield q, rng.normal(size=nq)


@pytest.fixture
def odd(tmp_path):
    path = tmp_path / "odd.toml"
    path.write_text(ODD_ROBOT)
    return path


def test_loader_reads_every_field_as_the_oracle_does(odd, tmp_path):
    no_products = tmp_path / "no_products.toml"                   # products default to 0
    no_products.write_text(ODD_ROBOT.replace("products = [0.1, -0.2, 0.3]\n", ""))
    for path in (robot.NOMINAL_FILE, odd, no_products):
        desc, ref = robot.load(path), oracle.load(path)
        bodies = [desc.base] + [link.body for link in desc.links]
        assert [b.mass for b in bodies] == [b.mass for b in ref.bodies]
        assert [b.inertia for b in bodies] == [b.diagonal for b in ref.bodies]
        assert [b.products for b in bodies] == [b.products for b in ref.bodies]
        assert desc.mount == ref.mount
        assert [link.com for link in desc.links] == [b.com for b in ref.links]
        assert [(l.dh.alpha, l.dh.l, l.dh.d) for l in desc.links] == list(ref.dh)
        assert all(isinstance(v, float) for b in bodies for v in (b.mass, *b.inertia))


def test_loader_names_the_file_and_the_missing_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(ODD_ROBOT.replace("com = [0.1, 0.2, -0.3]\n", ""))
    with pytest.raises(robot.ParameterError, match=rf"^{path}: links\[0\].com: missing$"):
        robot.load(path)


def test_inertia_matrix_puts_each_moment_on_its_axis(odd):
    desc, ref = robot.load(odd), oracle.load(odd)
    for body, expected in zip([desc.base] + [l.body for l in desc.links], ref.bodies):
        np.testing.assert_array_equal(body.inertia_matrix(), expected.tensor)


@pytest.mark.parametrize("which", ["nominal", "odd"])
def test_kinematics_and_attitude_match_the_oracle(which, odd):
    """Frames, CoMs, end effector, rotations, E and the base-torque maps: 1e-12 (products of a
    few rotations, rounding ~1e-16)."""
    path = robot.NOMINAL_FILE if which == "nominal" else odd
    desc, ref = robot.load(path), oracle.load(path)
    nq = 6 + desc.n_joints
    for q, qd in _states(10, 5, nq):
        for own, expected in zip(kinematics.frame_transforms(desc, q), oracle.frames(ref, q)):
            np.testing.assert_allclose(own, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kinematics.base_transform(q), oracle.frames(ref, q)[0],
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(kinematics.link_com_positions(desc, q),
                                   np.array(oracle.link_coms(ref, q)), rtol=0, atol=1e-12)
        np.testing.assert_allclose(kinematics.end_effector_position(desc, q),
                                   oracle.end_effector(ref, q), rtol=0, atol=1e-12)
        for own, expected in ((attitude.rot_x, oracle.rx), (attitude.rot_y, oracle.ry),
                              (attitude.rot_z, oracle.rz)):
            np.testing.assert_allclose(own(q[3]), expected(q[3]), rtol=0, atol=1e-15)
        e = oracle.euler_rate_matrix(q[3:6])
        np.testing.assert_allclose(attitude.body_rate_matrix(q[3:6]), e, rtol=0, atol=1e-15)
        tau = qd[3:6]
        np.testing.assert_allclose(attitude.generalized_from_body_torque(q[3:5], tau),
                                   e.T @ tau, rtol=0, atol=1e-14)
        np.testing.assert_allclose(attitude.body_torque_from_generalized(q[3:5], e.T @ tau),
                                   tau, rtol=0, atol=1e-12)


def test_generalized_force_and_actuation_accept_integer_inputs():
    # An integer list must not truncate the body torque's generalized force (dtype float).
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.0, 0.0, 0.0])
    u = [1, 2, 3, 4, 5, 6, 7, 8, 9]
    ref = oracle.load()
    np.testing.assert_allclose(generalized_force(q, u), oracle.generalized_force(ref, q, u),
                               rtol=0, atol=1e-13)
    force = [1, 2, 3, 4, 5, 6, 7, 8, 9]
    np.testing.assert_allclose(actuation(q, force), oracle.actuation(ref, q, force), rtol=0,
                               atol=1e-13)


def _clock_rhs(t, x, u, params):
    """x0' = cos(t), x1' = x0 (+ u): exact x0 = sin t, x1 = 1 - cos t from 0."""
    return np.array([math.cos(t), x[0] + u])


def test_rk4_on_a_time_dependent_right_hand_side():
    """From t = 0.7 over 1.3 s: RK4's error is C h^4 (measured 1.5e-7 at h = 0.1 s, 9.5e-9 at
    0.05 s, ratio 16.0; one step 9.3e-9); a wrong stage time (t - h/2) gives 3.9e-2."""
    t0, span = 0.7, 1.3
    x0 = np.array([math.sin(t0), 1 - math.cos(t0)])
    exact = np.array([math.sin(t0 + span), 1 - math.cos(t0 + span)])
    errors = [float(np.max(np.abs(integrate(_clock_rhs, t0, x0, 0.0, span, h, None) - exact)))
              for h in (0.1, 0.05)]
    assert errors[0] <= 1e-6 and 13.0 <= errors[0] / errors[1] <= 19.0, errors
    one = rk4_step(_clock_rhs, t0, x0, 0.0, 0.1, None)
    assert np.max(np.abs(one - np.array([math.sin(t0 + 0.1), 1 - math.cos(t0 + 0.1)]))) < 1e-8


@pytest.mark.parametrize("t0, tf", [(3.0, 11.0), (-2.0, 5.0)])
def test_quintic_with_a_start_time_other_than_zero(t0, tf):
    """quintic and quintic_coefficients against the closed form with t0 != 0 (1e-12: the
    coefficient solve loses digits to t^5 conditioning; the normalised form ~1e-15)."""
    q0, qf = references.PAPER_START, references.PAPER_END
    a = quintic_coefficients(q0, qf, t0, tf)
    for t in np.linspace(t0 - 1, tf + 1, 37):
        expected = references.quintic(t, q0, qf, t0, tf)
        for got, want in zip(quintic(t, q0, qf, t0, tf), expected):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
        if t0 <= t <= tf:
            powers = t ** np.arange(6)
            np.testing.assert_allclose(powers @ a, expected[0], rtol=0, atol=1e-10)
            d1 = np.array([0, 1, 2 * t, 3 * t**2, 4 * t**3, 5 * t**4])
            np.testing.assert_allclose(d1 @ a, expected[1], rtol=0, atol=1e-10)
            d2 = np.array([0, 0, 2, 6 * t, 12 * t**2, 20 * t**3])
            np.testing.assert_allclose(d2 @ a, expected[2], rtol=0, atol=1e-10)


def test_pitch_singularity_crossing_is_refused():
    x, prev = np.zeros(18), np.zeros(18)
    prev[4], x[4] = 1.5, 1.6                       # crosses pi/2 = 1.5708 between the steps
    prev[5] = x[5] = 2.0                           # yaw (cos < 0): must not mask the crossing
    with pytest.raises(SimulationError, match=(
            r"^pitch theta = 1\.6 rad at t = 2\.5 s is at the Euler-angle singularity "
            r"\(\|cos theta\| < 1e-6 or crossed\): the body-rate map of Eq\. 2 is not "
            r"invertible$")):
        check_state(x, 2.5, prev)
    prev[4], x[4] = 1.2, 1.3                       # near, not across
    prev[5], x[5] = 1.5, 1.7                       # a "crossing" of the yaw must not count
    check_state(x, 2.5, prev)
    x[4] = math.pi / 2 - 1e-7                      # |cos| = 1e-7 < 1e-6
    with pytest.raises(SimulationError, match="singularity"):
        check_state(x, 3.0)
    x[4] = math.acos(2e-6)                         # |cos| = 2e-6: allowed
    check_state(x, 3.0)


def test_gain_rules():
    """Kp > 0; Ki, Ks, G >= 0 with Ks + G > 0 per coordinate (docs/conventions.md)."""
    Gains(g=np.zeros(9)).validate()                # G = 0 switches the switching term off
    Gains(ki=np.zeros(9)).validate()               # Ki = 0: a PD sliding surface
    Gains(ks=np.zeros(9)).validate()               # Ks = 0 with G > 0: pure switching
    with pytest.raises(ValueError, match=r"^kp\[3\] = 0\.0: gain must be finite and > 0$"):
        Gains(kp=np.array([1, 1, 1, 0, 1, 1, 1, 1, 1.0])).validate()
    for name in ("ki", "ks"):
        with pytest.raises(ValueError, match=rf"^{name}\[3\] = -1\.0: gain must be finite and >= 0$"):
            Gains(**{name: np.array([1, 1, 1, -1, 1, 1, 1, 1, 1.0])}).validate()
    with pytest.raises(ValueError, match=r"^ks\[2\] = 0\.0 and g\[2\] = 0\.0: at least one"):
        Gains(ks=np.array([1, 1, 0, 1, 1, 1, 1, 1, 1.0]),
              g=np.array([1, 1, 0, 1, 1, 1, 1, 1, 1.0])).validate()
    with pytest.raises(ValueError, match=r"^g\[0\] = -0\.1: gain must be finite and >= 0$"):
        Gains(g=np.array([-0.1] + [0.1] * 8)).validate()
    Gains(kp=np.full(9, 1.0)).validate()           # 1 is a valid gain


def test_fuzzy_map_on_arrays_of_any_shape_and_its_limits():
    f = FuzzyMap(width=2.5)                        # not a partition: the weighted average
    s = np.linspace(-7, 7, 12).reshape(3, 4)
    expected = np.vectorize(lambda v: references.fuzzy(v, 5.0, 2.5, 5.0))(s)
    np.testing.assert_allclose(f(s), expected, rtol=0, atol=1e-12)
    FuzzyMap(n_sets=2, width=6.0)                  # two sets are enough
    with pytest.raises(ValueError, match=r"^fuzzy n_sets = 1: must be >= 2$"):
        FuzzyMap(n_sets=1)
    FuzzyMap(width=5.0 / 6.0 + 1e-9)               # just above half the spacing: valid
    with pytest.raises(ValueError, match=r"half the set spacing \(0\.833333\)"):
        FuzzyMap(width=5.0 / 6.0)


def test_disturbance_profile_is_the_papers_with_eq19_sign():
    profile = cfg.DisturbanceConfig().profile
    for t in np.linspace(0.0, 30.0, 61):
        # 1e-15 on values <= 0.4: cos(x) against sin(x + pi/2), one ulp apart
        np.testing.assert_allclose(profile(t), references.paper_disturbance(t), rtol=0,
                                   atol=1e-15)
    off = dataclasses.replace(profile, enabled=False)(3.0)
    assert off.shape == (9,) and off.dtype == float and not off.any()


def test_block_configurations_round_trip_every_value():
    """from_parameters(to_parameters) keeps every value, with none at its default (a field
    dropped on the way back to its default would pass with the defaults)."""
    from spacerobot import config as cfg
    rng = np.random.default_rng(8)
    plant = dict(cfg.PlantConfig().to_parameters())
    plant.update({k: v + 0.01 * (1 + rng.random()) for k, v in plant.items()
                  if k.startswith(("q0.", "qd0."))}, max_step=4e-4)
    back = cfg.PlantConfig.from_parameters(plant).to_parameters()
    assert back == plant
    traj = {**cfg.TrajectoryConfig().to_parameters(), "t0": 1.5, "tf": 12.5}
    assert cfg.TrajectoryConfig.from_parameters(traj).to_parameters() == traj
    dist = {k: (v + 0.1 if isinstance(v, float) else v)
            for k, v in cfg.DisturbanceConfig().to_parameters().items()}
    dist.update(enabled=False, gain=0.5)
    assert cfg.DisturbanceConfig.from_parameters(dist).to_parameters() == dist
    assert cfg.DisturbanceConfig().to_parameters()["enabled"] is True
    ctrl = {k: (v * 1.1 if isinstance(v, float) and not k.startswith("model.") else v)
            for k, v in cfg.ControllerConfig().to_parameters().items()}
    ctrl["mode"] = "SMC"
    assert cfg.ControllerConfig.from_parameters(ctrl).to_parameters() == ctrl


@pytest.mark.parametrize("field", ["mass", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz", "com_x",
                                   "com_y", "com_z", "dh_alpha", "dh_l", "dh_d"])
@pytest.mark.parametrize("body", ["base", "link2"])
def test_a_non_finite_robot_parameter_is_named(body, field):
    if body == "base" and field.startswith(("com_", "dh_")):
        field = {"com_x": "mount_x", "com_y": "mount_y", "com_z": "mount_z"}.get(field)
        if field is None:
            return
    params = robot.nominal().to_parameters()
    params[f"{body}.{field}"] = float("nan")
    with pytest.raises(robot.ParameterError,
                       match=rf"^{body}\.{field} = nan: must be a finite number$"):
        robot.RobotDescription.from_parameters(params)


@pytest.mark.parametrize("label", ["Kp", "Ki", "Ks", "G"])
def test_controller_gain_errors_name_the_fmu_variable(label):
    from spacerobot import config as cfg
    params = {**cfg.ControllerConfig().to_parameters(), f"{label}.th2": -1.0}
    rule = "> 0" if label == "Kp" else ">= 0"
    with pytest.raises(ValueError, match=rf"^{label}\.th2 = -1\.0: gain must be finite and "
                                         rf"{re.escape(rule)}$"):
        cfg.ControllerConfig.from_parameters(params)


def test_unknown_switching_mode_is_refused_by_name():
    from spacerobot.control import SlidingModeController
    from spacerobot.dynamics import RobotDynamics
    with pytest.raises(ValueError, match=r"^mode = 'PID': must be one of FSMC, SMC, BLSMC, NFSMC, "
                       r"STSMC, FREE$"):
        SlidingModeController(RobotDynamics(robot.nominal()), mode="PID")


def test_inertia_validity_rules_at_their_edges():
    """A lamina (I1 + I2 = I3) is physical; a zero or negative principal moment is not; the
    triangle inequality uses the two smallest moments (0.1 + 1.0 < 1.5 is refused even though
    1.0 + 1.0 >= 1.5)."""
    def body(diag):
        return robot.RigidBody(1.0, diag).validate("b")
    body((1.0, 2.0, 3.0))
    with pytest.raises(robot.ParameterError, match="triangle inequality I1 \\+ I2 >= I3$"):
        body((0.1, 1.0, 1.5))
    with pytest.raises(robot.ParameterError, match=r"smallest principal moment 0 kg m\^2\)$"):
        body((0.0, 1.0, 1.0))
    with pytest.raises(robot.ParameterError, match=r"smallest principal moment -3 kg m\^2\)$"):
        body((30.0, 30.0, -3.0))
