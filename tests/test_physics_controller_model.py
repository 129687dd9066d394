"""The controller's law against an independent implementation, with its own model
(verification/validate.py, check 8; verification/references.py)."""
import numpy as np
import pytest

from verification import lagrangian_oracle as oracle
from verification import references
from verification import validate as v
from spacerobot import config


def test_controller_law_equals_the_independent_law_for_its_model():
    """The law as the Controller FMU builds it from its parameters equals
    references.control_law (Eq. 20-26 written out, H and C qd from the oracle reading
    robot.toml) on 20 random states, with the nominal model and with the parametric-change
    model given as model.*. Tolerance 1e-10 relative: two exact formulations (pinocchio RNEA
    against the oracle's sum over bodies; measured ~2e-15). The two models' outputs differ by
    more than 1e-3 relative (measured 0.13): the law follows model.*, not the nominal robot."""
    checks = {c.name: c for c in v.check_controller_model(n=20)}
    for name in ("controller u = independent law (model = robot.toml)",
                 "controller u = independent law (model = parametric change)"):
        assert checks[name].measured <= 1e-10, checks[name]
    change = checks["controller u changes with its model (parametric vs nominal)"]
    assert change.passed, change


@pytest.mark.fmu
def test_controller_fmu_actuation_equals_the_independent_law(fmu_dir, tmp_path):
    """The Controller FMU (fmpy, constant inputs) outputs at t = 0 (integral of e still 0) the
    independent law's u, with the nominal model and with the parametric-change plant as its
    model.*. Tolerance 1e-10 relative: exact formulas on both sides (measured ~1e-15)."""
    import fmpy
    rng = np.random.default_rng(4)
    q = references.PAPER_START + rng.normal(scale=0.05, size=9)
    qd = rng.normal(scale=0.1, size=9)
    q_des, qd_des = references.PAPER_START, rng.normal(scale=0.05, size=9)
    qdd_des = rng.normal(scale=0.05, size=9)
    groups = {"q": q, "qd": qd, "q_des": q_des, "qd_des": qd_des, "qdd_des": qdd_des}
    names = [f"{g}.{n}" for g in groups for n in config.COORDINATES]
    values = np.concatenate(list(groups.values()))
    signals = np.array([(0.0, *values), (1.0, *values)],
                       dtype=[("time", float)] + [(n, float) for n in names])
    unzipdir = fmpy.extract(str(fmu_dir / "Controller.fmu"), unzipdir=str(tmp_path / "ctrl"))
    out = [f"u.{c}" for c in config.CHANNELS]
    nominal = oracle.load()
    for model in (nominal, oracle.parametric_change(nominal)):
        res = fmpy.simulate_fmu(unzipdir, stop_time=0.01, output_interval=1e-3, input=signals,
                                output=out, start_values=oracle.to_parameters(model, "model."))
        u = np.array([res[name][0] for name in out])
        expected, _ = references.control_law(model, q, qd, q_des, qd_des, qdd_des, np.zeros(9))
        err = np.max(np.abs(u - expected)) / np.max(np.abs(expected))
        assert err <= 1e-10, err
