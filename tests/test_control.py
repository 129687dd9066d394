"""The SMC / FSMC law on hand-computed inputs, and the controller's parameter checks."""
import numpy as np
import pytest

from spacerobot import config as cfg
from spacerobot import robot
from spacerobot.control import Gains, SlidingModeController, integrate_error, sliding_surface
from spacerobot.dynamics import RobotDynamics

HOME = np.zeros(9)


@pytest.fixture(scope="module")
def model():
    return RobotDynamics(robot.nominal())


def law(model, mode):
    return SlidingModeController(model, Gains(), mode)


@pytest.mark.parametrize("mode, switching", [("FSMC", 0.3), ("SMC", 1.0)])
def test_hand_computed_base_thrust(model, mode, switching):
    # At rest at q = 0 with an error of 0.1 m in x only: e_dot = 0, int(e) = 0, so
    # s_x = Kp e = 0.3 and qdd_cmd_x = Ki e + Ks s + G f(s) = 0.15 + 0.6 + 0.1 f(0.3),
    # f = 0.3 (fuzzy = identity on [-5, 5]) or 1 (sgn). C qd = 0 at rest, so
    # Q = H[:, 0] qdd_cmd_x and the x thrust is the total mass (128 kg) times qdd_cmd_x.
    q_des = HOME.copy()
    q_des[0] = 0.1
    u, s = law(model, mode).output(HOME, HOME, q_des, HOME, HOME, HOME)
    expected_acc = 0.15 + 0.6 + 0.1 * switching
    assert s[0] == pytest.approx(0.3, abs=1e-15) and not s[1:].any()
    assert u[0] == pytest.approx(128.0 * expected_acc, rel=1e-13)
    h = model.mass_matrix(HOME)
    np.testing.assert_allclose(u[3:6], h[3:6, 0] * expected_acc, atol=1e-12)  # E = I at q = 0


def test_zero_error_gives_computed_torque_feedforward(model):
    rng = np.random.default_rng(1)
    q, qd, qdd = rng.normal(size=9) * 0.3, rng.normal(size=9) * 0.1, rng.normal(size=9)
    for mode in ("FSMC", "SMC"):
        force, s = law(model, mode).generalized_force(q, qd, q, qd, qdd, HOME)
        assert not s.any()
        np.testing.assert_allclose(force, model.mass_matrix(q) @ qdd + model.bias_forces(q, qd),
                                   rtol=1e-12, atol=1e-12)


def test_sliding_surface_and_integral():
    g = Gains()
    e, ed, ei = np.full(9, 0.2), np.full(9, -0.1), np.full(9, 0.4)
    np.testing.assert_allclose(sliding_surface(e, ed, ei, g), -0.1 + 3 * 0.2 + 1.5 * 0.4)
    np.testing.assert_array_equal(integrate_error(ei, e, 1e-3), ei + 1e-3 * e)


def test_controller_parameters_round_trip_and_errors():
    params = cfg.ControllerConfig().to_parameters()
    assert cfg.ControllerConfig.from_parameters(params).mode == "FSMC"
    for key, value, message in [("mode", "PID", "mode = 'PID': must be one of FSMC, SMC"),
                                ("Kp.th2", -3.0, "Kp.th2 = -3.0: gain must be finite and > 0"),
                                ("G.x", float("nan"), "G.x = nan: must be a finite number"),
                                ("fuzzy.width", 0.0, "fuzzy width = 0.0"),
                                ("model.base.mass", 0.0, "model.base.mass = 0.0: must be > 0 kg")]:
        bad = dict(params, **{key: value})
        with pytest.raises(ValueError, match=message):
            cfg.ControllerConfig.from_parameters(bad)


def test_trajectory_and_plant_parameter_errors():
    traj = dict(cfg.TrajectoryConfig().to_parameters(), tf=0.0)
    with pytest.raises(ValueError, match="tf = 0.0: must be > t0 = 0.0"):
        cfg.TrajectoryConfig.from_parameters(traj)
    plant = dict(cfg.PlantConfig().to_parameters(), max_step=0.0)
    with pytest.raises(ValueError, match=r"max_step = 0.0: must be in \[1e-06, 1\] s"):
        cfg.PlantConfig.from_parameters(plant)


def test_every_block_parameter_is_documented():
    for config in (cfg.PlantConfig(), cfg.TrajectoryConfig(), cfg.ControllerConfig(),
                   cfg.DisturbanceConfig()):
        table = config.parameters()
        assert len({p.name for p in table}) == len(table), "duplicate parameter names"
        for p in table:
            assert p.description, p.name
            assert p.unit or isinstance(p.value, (bool, str)), p.name


@pytest.mark.parametrize("config", [cfg.PlantConfig(), cfg.TrajectoryConfig(),
                                    cfg.ControllerConfig(), cfg.DisturbanceConfig()],
                         ids=lambda c: type(c).__name__)
def test_every_parameter_reaches_its_configuration(config):
    """from_parameters puts each value where its declaration says: change one parameter at a
    time and exactly that parameter reads back changed (one declaration serves both ways)."""
    base = config.to_parameters()
    for name, value in base.items():
        if isinstance(value, str):
            new = "SMC" if value == "FSMC" else "FSMC"
        elif isinstance(value, bool):
            new = not value
        else:
            new = value + 0.01 * (abs(value) + 1.0) if name != "max_step" else 5e-4
        try:
            changed = type(config).from_parameters({**base, name: new}).to_parameters()
        except ValueError:  # a changed value may break a rule (e.g. the triangle inequality)
            continue
        diff = [k for k in base if changed[k] != base[k]]
        assert diff == [name], (name, diff)


def test_unknown_and_mistyped_parameters_are_refused():
    base = cfg.ControllerConfig().to_parameters()
    with pytest.raises(ValueError, match="Kp.th9: not a parameter of this block"):
        cfg.ControllerConfig.from_parameters({**base, "Kp.th9": 1.0})
    with pytest.raises(ValueError, match="mode = 3.0: must be a string"):
        cfg.ControllerConfig.from_parameters({**base, "mode": 3.0})
    with pytest.raises(ValueError, match="Kp.x = True: must be a real number"):
        cfg.ControllerConfig.from_parameters({**base, "Kp.x": True})


def test_pd_surface_and_pure_switching_are_legitimate():
    """Ki = 0 (PD sliding surface) and Ks = 0 with G > 0 (pure switching) are allowed; Kp = 0
    and Ks = G = 0 (no reaching law) are refused."""
    base = cfg.ControllerConfig().to_parameters()
    assert cfg.ControllerConfig.from_parameters({**base, "Ki.x": 0.0}).gains.ki[0] == 0.0
    assert cfg.ControllerConfig.from_parameters({**base, "Ks.y": 0.0}).gains.ks[1] == 0.0
    with pytest.raises(ValueError, match="Kp.z = 0.0: gain must be finite and > 0"):
        cfg.ControllerConfig.from_parameters({**base, "Kp.z": 0.0})
    with pytest.raises(ValueError, match="Ks.th1 = 0.0 and G.th1 = 0.0"):
        cfg.ControllerConfig.from_parameters({**base, "Ks.th1": 0.0, "G.th1": 0.0})
