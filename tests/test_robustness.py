"""Bad input gets a clear error and never crashes the host (run in child processes).

Status mapping (docs/fmus.md): pythonfmu turns a Python exception into fmi2Fatal and a False
from do_step into fmi2Discard. So an invalid parameter makes fmi2ExitInitializationMode return
fmi2Fatal (the standard would say fmi2Error; pythonfmu cannot return it there), and a refused
step returns fmi2Discard, each with an error-level log message naming the variable, its value
and the rule.

Each script runs twice: in the built FMU through fmpy in a child process (``fmu``) and on the
Python slave class in process (``python``: ``slave_driver``, what pythonfmu's wrapper does
around each call, no FMU built; the fast kill set of ``make mutation SCOPE=plumbing``).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import slave_driver
from native_helpers import native_dir  # noqa: F401  (the native twins, for build_dir)

DRIVER = Path(__file__).with_name("fmu_driver.py")
OK, DISCARD, FATAL = 0, 2, 4
NAN, INF = float("nan"), float("inf")
STEP = [["step", 0.0, 1e-3]]

# (fmu, case name, start values, actions, call that fails, expected status, log fragment)
INIT_CASES = [
    ("Plant", "negative mass", {"base.mass": -1.0}, "base.mass = -1.0: must be > 0 kg"),
    ("Plant", "zero link mass", {"link2.mass": 0.0}, "link2.mass = 0.0: must be > 0 kg"),
    ("Plant", "nan inertia", {"base.Ixx": NAN}, "base.Ixx = nan: must be a finite number"),
    ("Plant", "negative inertia", {"link1.Iyy": -0.1}, "not positive definite"),
    ("Plant", "triangle inequality", {"link3.Ixx": 2.0}, "violate the triangle inequality"),
    ("Plant", "product of inertia", {"base.Ixy": 40.0}, "not positive definite"),
    ("Plant", "zero internal step", {"max_step": 0.0}, "max_step = 0.0: must be in [1e-06, 1] s"),
    ("Plant", "vanishing internal step", {"max_step": 1e-300},
     "max_step = 1e-300: must be in [1e-06, 1] s"),
    ("Plant", "internal step of an hour", {"max_step": 3600.0},
     "max_step = 3600.0: must be in [1e-06, 1] s"),
    ("Controller", "no reaching law", {"Ks.x": 0.0, "G.x": 0.0},
     "Ks.x = 0.0 and G.x = 0.0: at least one reaching gain must be > 0"),
    ("Controller", "zero surface gain", {"Kp.th3": 0.0}, "Kp.th3 = 0.0: gain must be finite and > 0"),
    ("Plant", "start at singularity", {"q0.theta": math.pi / 2}, "Euler-angle singularity"),
    ("Plant", "infinite velocity", {"qd0.x": INF}, "qd0.x = inf: must be a finite number"),
    ("Plant", "infinite DH length", {"link1.dh_l": INF}, "link1.dh_l = inf"),
    ("Controller", "unknown mode", {"mode": "PID"}, "mode = 'PID': must be one of FSMC, SMC"),
    ("Controller", "zero fuzzy width", {"fuzzy.width": 0.0}, "fuzzy width = 0.0: must be"),
    ("Controller", "negative fuzzy width", {"fuzzy.width": -1.0}, "fuzzy width = -1.0"),
    ("Controller", "gappy fuzzy sets", {"fuzzy.width": 0.5}, "exceed half the set spacing"),
    ("Controller", "negative gain", {"Kp.x": -3.0}, "Kp.x = -3.0: gain must be finite and > 0"),
    ("Controller", "nan gain", {"Ks.th1": NAN}, "Ks.th1 = nan: must be a finite number"),
    ("Controller", "bad nominal model", {"model.link3.mass": -1.0}, "model.link3.mass = -1.0"),
    ("Trajectory", "tf equals t0", {"tf": 0.0}, "tf = 0.0: must be > t0 = 0.0"),
    ("Trajectory", "t0 after tf", {"t0": 25.0}, "tf = 20.0: must be > t0 = 25.0"),
    ("Trajectory", "nan end point", {"q_end.x": NAN}, "q_end.x = nan: must be a finite number"),
    ("Disturbance", "infinite frequency", {"omega.tau1": INF}, "omega.tau1 = inf"),
    ("Disturbance", "nan gain", {"gain": NAN}, "gain = nan: must be a finite number"),
]

STEP_CASES = [
    ("Plant", "nan actuation", {}, [["set", {"u.tau1": NAN}]] + STEP,
     "input u.tau1 = nan is not finite"),
    ("Plant", "infinite disturbance", {}, [["set", {"d.force_x": INF}]] + STEP,
     "input d.force_x = inf is not finite"),
    ("Controller", "nan measurement", {}, [["set", {"q.x": NAN}], ["get"]] + STEP,
     "outputs at t = 0.0 are invalid"),
    ("Trajectory", "zero step", {}, [["step", 0.0, 0.0]], "communicationStepSize = 0.0"),
    ("Trajectory", "negative step", {}, [["step", 0.0, -1e-3]], "communicationStepSize = -0.001"),
    ("Disturbance", "nan step", {}, [["step", 0.0, NAN]], "communicationStepSize = nan"),
    ("Plant", "wrong communication point", {}, [["step", 0.5, 1e-3]],
     "currentCommunicationPoint = 0.5 s, expected 0.0 s"),
    ("Controller", "past the stop time", {}, [["step", 0.0, 1e-3], ["step", 1e-3, 1e-3],
                                              ["step", 2e-3, 1e-3]], "passes the stop time"),
    ("Plant", "through the Euler singularity",
     {"q0.theta": math.pi / 2 - 1e-3, "qd0.theta": 10.0}, STEP, "Euler-angle singularity"),
    ("Plant", "diverging actuation", {}, [["set", {"u.tau2": 1e300}]] + STEP
     + [["step", 1e-3, 1e-3]], "not finite"),
    ("Plant", "one step of 1e6 s", {}, [["step", 0.0, 1e6]],
     "needs 1000000000 internal steps (at most 1000000 per call)"),
    ("Plant", "unresolved near the Euler singularity", {"q0.theta": 1.4, "qd0.theta": 1.0},
     [["step", k * 1e-3, 1e-3] for k in range(400)], "the motion is not resolved"),
    ("Plant", "doStep after a refused step", {}, [["set", {"u.tau1": NAN}]] + STEP + STEP,
     "fmi2DoStep is not allowed in state stepFailed"),
]

#: Calls that FMI 2.0 does not allow in the state the FMU is in, or on that variable. pythonfmu
#: can only refuse them by raising, which it reports as fmi2Fatal (docs/fmus.md).
MISUSE_CASES = [
    ("Plant", "setReal on an output", [["set", {"q.x": 1.0}]],
     "q.x: outputs cannot be set (only inputs and parameters)"),
    ("Controller", "setReal on an output", [["set", {"u.tau1": 1.0}]],
     "u.tau1: outputs cannot be set"),
    ("Plant", "setReal after a refused step", [["set", {"u.tau1": NAN}]] + STEP
     + [["set", {"u.tau1": 0.0}]], "fmi2Set is not allowed in state stepFailed"),
    ("Controller", "String parameter after initialization", [["set", {"mode": "SMC"}]],
     "mode: fixed parameters cannot change after initialization"),
    ("Disturbance", "Boolean parameter after initialization", [["set", {"enabled": False}]],
     "enabled: fixed parameters cannot change after initialization"),
]


def _drive(fmu_dir: Path, fmu: str, scripts: list[dict], tmp_path: Path) -> list[dict]:
    spec = tmp_path / f"{fmu}-{len(scripts)}.json"
    spec.write_text(json.dumps(scripts))
    proc = subprocess.run([sys.executable, str(DRIVER), str(fmu_dir / f"{fmu}.fmu"), str(spec)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"the host process died ({proc.returncode}):\n{proc.stderr}"
    return [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]


def _script(name, start, actions, stop=None):
    return {"name": name, "start": start, "actions": actions, "stop": stop}


@pytest.fixture(scope="module", params=[pytest.param("fmu", marks=pytest.mark.fmu), "python"])
def drive(request, tmp_path_factory):
    """``drive(fmu, scripts)``: the results of the scripts, each on a fresh instance of the
    built FMU (child process) or of its Python slave class (in process)."""
    if request.param == "python":
        return lambda fmu, scripts: [slave_driver.run(fmu, script) for script in scripts]
    fmu_dir = request.getfixturevalue("fmu_dir")
    tmp = tmp_path_factory.mktemp("robustness")
    return lambda fmu, scripts: _drive(fmu_dir, fmu, scripts, tmp)


@pytest.fixture(scope="module")
def results(drive):
    out = {}
    for fmu in ("Plant", "Controller", "Trajectory", "Disturbance"):
        scripts = [_script(n, s, STEP) for f, n, s, _ in INIT_CASES if f == fmu]
        scripts += [_script(n, s, a, 2.5e-3 if "stop" in n else None)
                    for f, n, s, a, _ in STEP_CASES if f == fmu]
        for r in drive(fmu, scripts):
            out[(fmu, r["name"])] = r
    return out


def test_enough_bad_inputs_are_tried():
    assert len(INIT_CASES) + len(STEP_CASES) + len(MISUSE_CASES) >= 40


@pytest.mark.parametrize("fmu, name, start, message", INIT_CASES,
                         ids=[f"{c[0]}-{c[1]}" for c in INIT_CASES])
def test_invalid_parameter_fails_initialization(results, fmu, name, start, message):
    r = results[(fmu, name)]
    statuses = dict((c[0], c[1]) for c in r["calls"])
    assert statuses["exit"] == FATAL
    assert any(line.startswith("error:") and message in line for line in r["log"]), r["log"]


@pytest.mark.parametrize("fmu, name, start, actions, message", STEP_CASES,
                         ids=[f"{c[0]}-{c[1]}" for c in STEP_CASES])
def test_refused_step_is_discarded_with_a_message(results, fmu, name, start, actions, message):
    r = results[(fmu, name)]
    steps = [c[1] for c in r["calls"] if c[0] == "step"]
    assert steps[-1] == DISCARD and all(s in (OK, DISCARD) for s in steps)
    assert any(line.startswith("error:") and message in line for line in r["log"]), r["log"]


@pytest.mark.parametrize("fmu, name, actions, message", MISUSE_CASES,
                         ids=[f"{c[0]}-{c[1]}" for c in MISUSE_CASES])
def test_call_not_allowed_by_the_standard_is_refused(drive, fmu, name, actions, message):
    (r,) = drive(fmu, [_script(name, {}, actions)])
    assert r["calls"][-1][1] == FATAL, r["calls"]  # refused, never OK
    assert any(line.startswith("error:") and message in line for line in r["log"]), r["log"]


def test_no_step_near_the_singularity_returns_a_wrong_state_as_ok(drive):
    """Free flight from theta = 1.4 rad rising at 1 rad/s: the kinetic energy is conserved in
    every step the Plant accepts, and the step where the attitude reaches the singularity is
    refused with a message. Measured: 163 steps accepted, largest drift 9.0e-6 relative (the
    resolution limit, 0.1 rad per step, lets the error grow a little as the rates rise towards
    the singularity); asserted <= 2e-5. The blow-up accepted before was a factor 1e8."""
    actions = [["values", ["kinetic_energy"]]]
    for k in range(400):
        actions += [["step", k * 1e-3, 1e-3], ["values", ["kinetic_energy"]]]
    (r,) = drive("Plant", [_script("energy", {"q0.theta": 1.4, "qd0.theta": 1.0}, actions)])
    calls = r["calls"][4:]
    energy0 = calls[0][2][0]
    accepted = [calls[i + 1][2][0] for i in range(1, len(calls) - 1, 2) if calls[i][1] == OK]
    assert len(accepted) > 100 and DISCARD in [c[1] for c in calls if c[0] == "step"]
    assert max(abs(e - energy0) for e in accepted) <= 2e-5 * energy0
    assert any("the motion is not resolved" in line or "singularity" in line for line in r["log"])


def test_state_before_a_refused_step_restores_a_usable_instance(drive):
    actions = [["step", 0.0, 1e-3], ["save"], ["set", {"u.tau1": NAN}], ["step", 1e-3, 1e-3],
               ["restore"], ["set", {"u.tau1": 0.1}], ["step", 1e-3, 1e-3], ["get"]]
    (r,) = drive("Plant", [_script("restore", {}, actions)])
    kinds = [(c[0], c[1]) for c in r["calls"]]
    assert kinds[-5:] == [("step", DISCARD), ("restore", OK), ("set", OK), ("step", OK),
                          ("get", OK)]
    assert r["calls"][-1][2] is True  # outputs finite


def test_unknown_value_reference_and_late_parameter(drive):
    scripts = [_script("bad vr", {}, [["get_vr", 100000]]),
               _script("late parameter", {}, [["set", {"base.mass": 50.0}]] + STEP + [["get"]])]
    bad_vr, late = drive("Plant", scripts)
    assert bad_vr["calls"][-1] == ["get_vr", FATAL]
    assert any("value reference 100000 is not a Real variable of Plant" in l
               for l in bad_vr["log"])
    assert [c[1] for c in late["calls"][-1:]] == [FATAL]  # refused, nothing applied
    assert any("base.mass: fixed parameters cannot change after initialization" in l
               for l in late["log"])


EXTREMES = [0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, NAN, INF, -INF, 1e6, -1e6]


def _random_actions(inputs: list[str], rng, n_steps: int) -> list:
    actions, t = [["save"]], 0.0
    for _ in range(n_steps):
        values = {}
        for name in rng.choice(inputs, size=min(len(inputs), 4), replace=False) if inputs else []:
            values[str(name)] = float(rng.choice(EXTREMES) if rng.random() < 0.3
                                      else rng.normal() * 10 ** rng.uniform(-3, 3))
        if values:
            actions.append(["set", values])
        actions.append(["get"])
        h = 1e-3 if rng.random() < 0.9 else float(rng.choice([0.0, -1e-3, NAN, 1e-2]))
        actions += [["step", t, h], ["checkpoint"]]
        if math.isfinite(h) and h > 0:
            actions.append(["get"])
            t_next = t + h
        else:
            t_next = t
        t = t_next
    return actions


@pytest.mark.fmu
@pytest.mark.slow
def test_random_and_extreme_inputs_always_give_a_defined_status(fmu_dir, tmp_path):
    from fmpy import read_model_description

    rng = np.random.default_rng(7)
    tried = 0
    for fmu in ("Plant", "Controller", "Trajectory", "Disturbance"):
        md = read_model_description(str(fmu_dir / f"{fmu}.fmu"))
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        scripts = [_script(f"random {k}", {}, _random_actions(inputs, rng, 150))
                   for k in range(3)]
        for r in _drive(fmu_dir, fmu, scripts, tmp_path):
            for i, call in enumerate(r["calls"]):
                assert call[1] in (OK, DISCARD), (fmu, r["name"], call)
                tried += 1
                if call[0] == "get" and not call[2]:
                    # non-finite outputs are never silent: an error message says so
                    assert any("invalid" in l or "not finite" in l for l in r["log"])
            # when the master kept going after a discard, later steps still get a status
    assert tried > 3000


# -- issue 28: wrong results returned as success ------------------------------------------------
@pytest.fixture(params=["pythonfmu", "native"])
def build_dir(request):
    """The folder of the pythonfmu FMUs, or of their native twins (built if stale)."""
    return request.getfixturevalue("fmu_dir" if request.param == "pythonfmu" else "native_dir")


def test_a_diagnostic_that_is_not_finite_is_never_returned_as_ok(build_dir, tmp_path):
    """q0.x = 1e308: the state is finite but the momentum is not (inf - inf): reading it is an
    error naming the output, not fmi2OK with NaN."""
    from fmpy.fmi1 import FMICallException
    from fmu_helpers import Fmu
    fmu = Fmu(build_dir, "Plant", tmp_path)
    s, vr = fmu.instance(), fmu.vr
    s.setupExperiment(startTime=0.0)
    s.setReal([vr["q0.x"], vr["qd0.x"]], [1e308, 1e308])
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(FMICallException):
        s.getReal([vr["momentum.x"], vr["kinetic_energy"]])


def test_a_communication_point_is_checked_relative_to_the_step(build_dir, tmp_path):
    """After steps of 1e-12 s, a doStep whose communication point is 5e-10 s off is refused
    (it used to be accepted: the tolerance was 1e-9 s whatever the step)."""
    from fmu_helpers import Fmu
    fmu = Fmu(build_dir, "Trajectory", tmp_path)
    s = fmu.instance()
    fmu.initialize(s)
    from fmpy.fmi1 import FMICallException
    t = 0.0
    for _ in range(3):
        s.doStep(t, 1e-12)  # raises unless fmi2OK
        t += 1e-12
    with pytest.raises(FMICallException):
        s.doStep(t + 5e-10, 1e-12)
    s.doStep(t, 1e-12)  # the right point still steps
