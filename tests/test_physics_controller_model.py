"""The controller's nominal model is the plant's model (verification/validate.py, check 8)."""
import numpy as np
import pytest

from verification import validate as v
from spacerobot import config
from spacerobot.control import SlidingModeController
from spacerobot.dynamics import RobotDynamics, generalized_force


def test_controller_model_bitwise_equal_to_plant():
    """With identical parameters (both rebuilt from their FMU parameter dictionaries), the
    controller's H and C qd are bitwise equal to the plant's on 20 random states (tolerance
    0: same code, same inputs, deterministic), and the control law's output equals
    H qdd_cmd + C qd computed from the plant's RobotDynamics (tolerance 1e-10 relative: RNEA
    against CRBA times a vector, exact formulations)."""
    checks = {c.name: c for c in v.check_controller_model(n=20)}
    assert checks["controller nominal H, C qd = plant's (bitwise)"].measured == 0.0
    c = checks["controller output = H qdd_cmd + C qd (plant dynamics)"]
    assert c.measured <= 1e-10, c


def test_controller_model_attribute_is_plant_model():
    """SlidingModeController(model=RobotDynamics(desc)).model gives bitwise the same H and C qd
    as a separate RobotDynamics(desc) (the plant's)."""
    desc = config.PlantConfig().robot
    law = SlidingModeController(model=RobotDynamics(desc))
    plant = RobotDynamics(desc)
    for q, qd in v.random_states(10, seed=2):
        assert np.array_equal(law.model.mass_matrix(q), plant.mass_matrix(q))
        assert np.array_equal(law.model.bias_forces(q, qd), plant.bias_forces(q, qd))


@pytest.mark.fmu
def test_controller_fmu_actuation_equals_plant_model_law(tmp_path):
    """The Controller FMU (run through fmpy, default parameters, constant inputs) outputs at
    t = 0 (integral of e still 0) the u whose generalized force is H(q) qdd_cmd + C qd from the
    plant's RobotDynamics. Tolerance 1e-10 relative: same exact formulas in another process
    path (FMU staging copies the core)."""
    import fmpy
    from fmus import build as build_fmus
    rng = np.random.default_rng(4)
    q = config.Q_START + rng.normal(scale=0.05, size=9)
    qd = rng.normal(scale=0.1, size=9)
    q_des = config.Q_START
    qd_des = rng.normal(scale=0.05, size=9)
    qdd_des = rng.normal(scale=0.05, size=9)
    groups = {"q": q, "qd": qd, "q_des": q_des, "qd_des": qd_des, "qdd_des": qdd_des}
    names = [f"{g}.{n}" for g in groups for n in config.COORDINATES]
    values = np.concatenate(list(groups.values()))
    signals = np.array([(0.0, *values), (1.0, *values)],
                       dtype=[("time", float)] + [(n, float) for n in names])
    path = build_fmus.build_fmu("Controller", tmp_path)
    unzipdir = fmpy.extract(str(path), unzipdir=str(tmp_path / "ctrl"))
    out = [f"u.{c}" for c in config.CHANNELS]
    res = fmpy.simulate_fmu(unzipdir, stop_time=0.01, output_interval=1e-3, input=signals,
                            output=out)
    u = np.array([res[name][0] for name in out])
    ctrl = config.ControllerConfig()
    plant = RobotDynamics(config.PlantConfig().robot)
    ref = v.controller_reference(plant, ctrl.gains, ctrl.mode, ctrl.fuzzy, q, qd, q_des,
                                 qd_des, qdd_des, np.zeros(9))
    err = np.max(np.abs(generalized_force(q, u) - ref)) / np.max(np.abs(ref))
    assert err <= 1e-10, err
