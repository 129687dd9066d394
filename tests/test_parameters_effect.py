"""Every parameter each FMU declares changes its outputs the way an independent model says.

The cases are generated from the parameter declarations (the ``to_parameters`` dictionaries
the FMUs register, checked equal to each FMU's modelDescription), so a new parameter without a
rule here fails ``test_every_declared_parameter_has_exactly_one_rule``. For each parameter:
set it to a perturbed value in a fresh FMU instance (fmpy), run a short fixed experiment, and
assert (a) the outputs equal the independent expectation computed from the same parameter
values (verification/lagrangian_oracle.py, verification/references.py) and (b) they differ from
the default run (the parameter is not ignored). This kills e.g. a Controller that ignores its
``model.*`` (always the nominal robot) or a Trajectory that ignores ``t0``.

Experiments (all 1 ms communication steps unless said):
* Plant: from q0 (default) with rates QD_TEST, constant u = U_TEST and d = D_TEST for 10 ms;
  outputs at t = 0 (q, qd, ee, momentum, angular momentum, kinetic energy) and q, qd at 10 ms.
  Expected: the oracle (robot from the named parameters) integrated by DOP853 at 1e-13.
  Tolerance 1e-11 on max |y - y_exp| / max(1, |y_exp|): RK4 over 10 steps against DOP853,
  measured <= 2.0e-15 over all Plant cases.
* Controller: constant inputs with sliding surfaces spread over [-6, 6] (so that the fuzzy
  map's saturation, slopes and widths all matter), outputs u, s at t = 0 and after 1, 2, 3 steps
  (the error integral grows). Expected: references.control_law. Tolerance 1e-11, measured
  <= 5.2e-15 (pinocchio RNEA against the oracle).
* Trajectory: q_des, qd_des, qdd_des at 0 .. 25 s every 0.1 s against the closed-form quintic.
  Tolerance 1e-13 (measured <= 2.2e-16).
* Disturbance: d at 0 .. 5 s every 0.05 s against gain * A sin(omega t + phase).
  Tolerance 1e-15 absolute (measured 0: the same sines).
"Differs from the default": max |y - y_default| / max(1, |y_default|) > 1e-6, far above the
tolerances (the smallest measured effect is 5e-6, of model.link1.Ixz), except where physics
says the outputs cannot change (NO_EFFECT, where the independent model must agree).
"""
from __future__ import annotations

import re

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_helpers import Fmu
from spacerobot import config as cfg
from verification import lagrangian_oracle as oracle
from verification import references

pytestmark = pytest.mark.fmu
COORDS = ("x", "y", "z", "phi", "theta", "psi", "th1", "th2", "th3")
CHANNELS = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z",
            "tau1", "tau2", "tau3")
H = 1e-3
SENSITIVITY = 1e-6

#: what the FMUs register (fmus/<block>/<block>.py: add_parameters(<these>))
DECLARED = {
    "Plant": cfg.PlantConfig().to_parameters(),
    "Controller": cfg.ControllerConfig().to_parameters(),
    "Trajectory": cfg.TrajectoryConfig().to_parameters(),
    "Disturbance": cfg.DisturbanceConfig().to_parameters(),
}


def _diagonal(params, name):
    body = name.rsplit(".", 1)[0]
    return [params[f"{body}.I{a}{a}"] for a in "xyz"]


#: (pattern, perturbed value from (default, all defaults, name)). Robot rules apply to the
#: Plant's robot and to the Controller's model.* alike.
RULES = [
    (r"(^|\.)(base|link\d+)\.mass$", lambda v, p, n: 1.1 * v),
    # + 0.5 % of the body's largest moment keeps I1 + I2 >= I3 for every body of robot.toml
    (r"(^|\.)(base|link\d+)\.I(xx|yy|zz)$", lambda v, p, n: v + 0.005 * max(_diagonal(p, n))),
    (r"(^|\.)(base|link\d+)\.I(xy|xz|yz)$", lambda v, p, n: v + 0.05 * min(_diagonal(p, n))),
    (r"(^|\.)(link\d+)\.com_[xyz]$", lambda v, p, n: v + 0.01),
    (r"(^|\.)base\.mount_[xyz]$", lambda v, p, n: v + 0.01),
    (r"(^|\.)link\d+\.dh_(alpha|l|d)$", lambda v, p, n: v + 0.01),
    (r"^q0\.", lambda v, p, n: v + 0.01),
    (r"^qd0\.", lambda v, p, n: v + 0.01),
    (r"^max_step$", None),                              # test_max_step_converges_at_rk4_order
    (r"^(Kp|Ki|Ks|G)\.", lambda v, p, n: 1.3 * v),
    (r"^fuzzy\.input_range$", lambda v, p, n: 4.0),
    (r"^fuzzy\.width$", lambda v, p, n: 2.2),
    (r"^fuzzy\.output_range$", lambda v, p, n: 4.0),
    (r"^mode$", lambda v, p, n: "SMC"),
    (r"^boundary_layer$", lambda v, p, n: 0.8),
    (r"^nonlinear_fuzzy\.", lambda v, p, n: v + 0.1),   # keeps the singletons increasing
    (r"^supertwisting\.(lambda|alpha)$", lambda v, p, n: 1.2 * v),
    (r"^q_(start|end)\.", lambda v, p, n: v + 0.05),
    (r"^t0$", lambda v, p, n: 2.0),
    (r"^tf$", lambda v, p, n: 15.0),
    (r"^enabled$", lambda v, p, n: False),
    (r"^gain$", lambda v, p, n: 0.5),
    (r"^amplitude\.", lambda v, p, n: 1.5 * v),
    (r"^omega\.", lambda v, p, n: v + 0.2),
    (r"^phase\.", lambda v, p, n: v + 0.3),
]


#: Parameters whose perturbation cannot change these outputs, and why (asserted both ways).
NO_EFFECT = {
    name: "the last twist only turns DH frame 3 about x3; link 3's CoM lies on x3 and its "
          "inertia is symmetric about x3 (Iyy = Izz), so neither H nor any output changes"
    for name in ("link3.dh_alpha", "model.link3.dh_alpha")
}
# The reaching laws beyond the paper read their parameters only in their own mode; this
# experiment runs the default FSMC. Their effect in their mode: tests/test_controller_modes.py.
NO_EFFECT.update({name: "read only in its own mode (BLSMC, NFSMC, STSMC); the experiment runs "
                        "the default FSMC"
                  for name in DECLARED["Controller"]
                  if name == "boundary_layer" or name.startswith(("nonlinear_fuzzy.",
                                                                  "supertwisting."))})


def rules_for(name):
    return [rule for pattern, rule in RULES if re.search(pattern, name)]


CASES = [(model, name) for model, params in DECLARED.items() for name in params
         if rules_for(name) and rules_for(name)[0] is not None]


# -- the FMU side -------------------------------------------------------------------------------
def _set(fmu: Fmu, slave, values: dict) -> None:
    for key, value in values.items():
        vr = [fmu.vr[key]]
        if isinstance(value, bool):
            slave.setBoolean(vr, [value])
        elif isinstance(value, str):
            slave.setString(vr, [value])
        else:
            slave.setReal(vr, [float(value)])


def run_fmu(fmu: Fmu, parameters: dict, inputs: dict, outputs: list[str], read_at: list[int],
            step: float = H) -> np.ndarray:
    """Fresh instance; parameters in Initialization Mode, constant inputs; the outputs after
    each step count in ``read_at`` (0 = after initialization), stacked."""
    slave = fmu.instance()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    _set(fmu, slave, parameters)
    _set(fmu, slave, inputs)
    slave.exitInitializationMode()
    vrs = [fmu.vr[n] for n in outputs]
    rows, k = [], 0
    for target in read_at:
        while k < target:
            slave.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            k += 1
        rows.append(slave.getReal(vrs))
    Fmu.close(slave)
    return np.array(rows)


# -- the experiments and their independent expectations -----------------------------------------
QD_TEST = np.array([0.05, -0.03, 0.02, 0.1, 0.02, 0.12, 0.3, -0.25, 0.4])
U_TEST = np.array([3.0, -2.0, 1.5, 0.8, -0.6, 0.5, 0.4, -0.3, 0.2])
D_TEST = np.array([0.1, 0.2, -0.1, 0.05, 0.1, -0.2, 0.05, 0.02, -0.04])
PLANT_OUT = ([f"q.{c}" for c in COORDS] + [f"qd.{c}" for c in COORDS] + [f"ee.{a}" for a in "xyz"]
             + [f"momentum.{a}" for a in "xyz"] + [f"angular_momentum.{a}" for a in "xyz"]
             + ["kinetic_energy"])


def plant_experiment(fmu, params):
    rows = run_fmu(fmu, params, {**{f"u.{c}": v for c, v in zip(CHANNELS, U_TEST)},
                                 **{f"d.{c}": v for c, v in zip(CHANNELS, D_TEST)}},
                   PLANT_OUT, [0, 10])
    return np.concatenate((rows[0], rows[1, :18]))


def plant_expected(params):
    robot = oracle.from_parameters(params)
    q0 = np.array([params[f"q0.{c}"] for c in COORDS])
    qd0 = np.array([params[f"qd0.{c}"] for c in COORDS])
    xs = oracle.simulate_held(robot, np.concatenate((q0, qd0)), [0.0, 10 * H],
                              [U_TEST + D_TEST], rtol=1e-13, atol=1e-13)
    lin, ang, _ = oracle.momenta(robot, q0, qd0)
    return np.concatenate((q0, qd0, oracle.end_effector(robot, q0), lin, ang,
                           [oracle.kinetic_energy(robot, q0, qd0)], xs[-1]))


S_TARGET = np.array([-6.0, -4.1, -2.3, -0.7, 0.4, 1.9, 3.3, 4.6, 5.8])
CTRL_Q = references.PAPER_START + np.array([0.01, -0.02, 0.015, 0.01, -0.01, 0.02, -0.015,
                                            0.01, 0.02])
CTRL_E = np.array([0.02, -0.03, 0.01, 0.04, -0.02, 0.03, -0.01, 0.02, 0.05])
CTRL_QD_DES = np.array([0.1, -0.2, 0.05, 0.1, 0.0, -0.1, 0.2, 0.1, -0.1])
CTRL_INPUTS = {"q": CTRL_Q, "q_des": CTRL_Q + CTRL_E, "qd_des": CTRL_QD_DES,
               "qd": CTRL_QD_DES - (S_TARGET - 3.0 * CTRL_E),     # s = e' + Kp e at t = 0
               "qdd_des": np.array([0.3, -0.1, 0.2, 0.05, -0.2, 0.1, 0.4, -0.3, 0.2])}
CTRL_OUT = [f"u.{c}" for c in CHANNELS] + [f"s.{c}" for c in COORDS]
CTRL_READ = [0, 1, 2, 3]


def controller_experiment(fmu, params):
    inputs = {f"{g}.{c}": v for g, vec in CTRL_INPUTS.items() for c, v in zip(COORDS, vec)}
    return run_fmu(fmu, params, inputs, CTRL_OUT, CTRL_READ).ravel()


def controller_expected(params):
    gains = {g: np.array([params[f"{g}.{c}"] for c in COORDS]) for g in ("Kp", "Ki", "Ks", "G")}
    fuzzy = {k: params[f"fuzzy.{k}"] for k in ("input_range", "width", "output_range")}
    model = oracle.from_parameters(params, prefix="model.")
    rows = []
    for k in CTRL_READ:
        e_int = k * H * CTRL_E                          # forward Euler, e held
        u, s = references.control_law(model, CTRL_INPUTS["q"], CTRL_INPUTS["qd"],
                                      CTRL_INPUTS["q_des"], CTRL_INPUTS["qd_des"],
                                      CTRL_INPUTS["qdd_des"], e_int, mode=params["mode"],
                                      gains=gains, fuzzy_params=fuzzy)
        rows.append(np.concatenate((u, s)))
    return np.concatenate(rows)


TRAJ_OUT = [f"{g}.{c}" for g in ("q_des", "qd_des", "qdd_des") for c in COORDS]
TRAJ_STEP = 0.1
TRAJ_READ = list(range(0, 251, 3))


def trajectory_experiment(fmu, params):
    return run_fmu(fmu, params, {}, TRAJ_OUT, TRAJ_READ, step=TRAJ_STEP).ravel()


def trajectory_expected(params):
    q0 = [params[f"q_start.{c}"] for c in COORDS]
    qf = [params[f"q_end.{c}"] for c in COORDS]
    return np.concatenate([np.concatenate(references.quintic(k * TRAJ_STEP, q0, qf,
                                                             params["t0"], params["tf"]))
                           for k in TRAJ_READ])


DIST_OUT = [f"d.{c}" for c in CHANNELS]
DIST_STEP = 0.05
DIST_READ = list(range(0, 101, 5))


def disturbance_experiment(fmu, params):
    return run_fmu(fmu, params, {}, DIST_OUT, DIST_READ, step=DIST_STEP).ravel()


def disturbance_expected(params):
    vec = {k: [params[f"{k}.{c}"] for c in CHANNELS] for k in ("amplitude", "omega", "phase")}
    return np.concatenate([references.sinusoid(k * DIST_STEP, vec["amplitude"], vec["omega"],
                                               vec["phase"], params["gain"], params["enabled"])
                           for k in DIST_READ])


EXPERIMENTS = {
    # model: (base parameters beyond the defaults, run, expectation, tolerance)
    "Plant": ({f"qd0.{c}": v for c, v in zip(COORDS, QD_TEST)}, plant_experiment,
              plant_expected, 1e-11),
    "Controller": ({}, controller_experiment, controller_expected, 1e-11),
    "Trajectory": ({}, trajectory_experiment, trajectory_expected, 1e-13),
    "Disturbance": ({}, disturbance_experiment, disturbance_expected, 1e-15),
}


def _scaled(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.maximum(1.0, np.abs(b))))


@pytest.fixture(scope="module")
def fmus(fmu_dir, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("parameters")
    return {m: Fmu(fmu_dir, m, tmp) for m in DECLARED}


@pytest.fixture(scope="module")
def defaults(fmus):
    """Per FMU: (base parameters, outputs of the default run)."""
    out = {}
    for model, (extra, experiment, expected, tol) in EXPERIMENTS.items():
        params = {**DECLARED[model], **extra}
        y = experiment(fmus[model], params)
        assert _scaled(y, expected(params)) <= tol, model     # the default run is right too
        out[model] = (params, y)
    return out


def test_every_declared_parameter_has_exactly_one_rule(fmu_dir):
    for model, params in DECLARED.items():
        md = read_model_description(str(fmu_dir / f"{model}.fmu"))
        declared = [v.name for v in md.modelVariables if v.causality == "parameter"]
        assert declared == list(params), model
        for name in declared:
            assert len(rules_for(name)) == 1, (model, name, rules_for(name))


@pytest.mark.parametrize("model, name", CASES, ids=[f"{m}-{n}" for m, n in CASES])
def test_parameter_changes_the_outputs_as_the_independent_model_says(fmus, defaults, model,
                                                                      name):
    base, y_default = defaults[model]
    _, experiment, expected, tol = EXPERIMENTS[model]
    params = dict(base)
    params[name] = rules_for(name)[0](base[name], base, name)
    y = experiment(fmus[model], params)
    err = _scaled(y, expected(params))
    assert err <= tol, f"{model} {name} = {params[name]!r}: off the independent model by {err:.3g}"
    change = _scaled(y, y_default)
    if name in NO_EFFECT:
        assert change <= tol and _scaled(expected(params), expected(base)) <= tol, NO_EFFECT[name]
    else:
        assert change > SENSITIVITY, f"{model} {name}: no effect on the outputs ({change:.3g})"


def test_max_step_converges_at_rk4_order(fmus):
    """max_step only sets the plant's internal RK4 step: over one 0.1 s communication step the
    error against the oracle (DOP853, 1e-13) falls by 2^4 = 16 per halving (band 12 .. 20, the
    h^5 term still visible at 50 ms), and at the default 1 ms it is at rounding level."""
    fmu = fmus["Plant"]
    base = {**DECLARED["Plant"], **{f"qd0.{c}": 4 * v for c, v in zip(COORDS, QD_TEST)}}
    inputs = {f"u.{c}": v for c, v in zip(CHANNELS, U_TEST)}
    q0 = np.array([base[f"q0.{c}"] for c in COORDS])
    qd0 = np.array([base[f"qd0.{c}"] for c in COORDS])
    exact = oracle.simulate_held(oracle.from_parameters(base), np.concatenate((q0, qd0)),
                                 [0.0, 0.1], [U_TEST], rtol=1e-13, atol=1e-13)[-1]
    outs = [f"q.{c}" for c in COORDS] + [f"qd.{c}" for c in COORDS]
    errors = []
    for max_step in (0.05, 0.025, 1e-3):
        y = run_fmu(fmu, {**base, "max_step": max_step}, inputs, outs, [1], step=0.1)[0]
        errors.append(float(np.max(np.abs(y - exact))))
    assert 12.0 <= errors[0] / errors[1] <= 20.0, errors
    assert errors[2] <= 1e-12 < errors[1], errors


def test_trajectory_t0_and_tf_shift_the_manoeuvre(fmus):
    """Shifting t0 and tf by 2 s shifts the desired trajectory by 2 s: q(t; t0 + 2, tf + 2) =
    q(t - 2; t0, tf), held at q_start before (bitwise equal within the quintic's rounding,
    1e-15)."""
    fmu = fmus["Trajectory"]
    base = DECLARED["Trajectory"]
    shifted = {**base, "t0": base["t0"] + 2.0, "tf": base["tf"] + 2.0}
    read = list(range(20, 251, 1))                           # t = 2.0 .. 25.0 s
    y_shift = run_fmu(fmu, shifted, {}, TRAJ_OUT, read, step=TRAJ_STEP)
    y_base = run_fmu(fmu, base, {}, TRAJ_OUT, [k - 20 for k in read], step=TRAJ_STEP)
    np.testing.assert_allclose(y_shift, y_base, rtol=0, atol=1e-15)
    before = run_fmu(fmu, shifted, {}, TRAJ_OUT[:9], [0, 10, 19], step=TRAJ_STEP)
    np.testing.assert_array_equal(before, np.tile([base[f"q_start.{c}"] for c in COORDS],
                                                  (3, 1)))
