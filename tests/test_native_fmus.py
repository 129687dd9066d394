"""FMI behaviour of the native FMUs: validation, status codes and messages, life cycle, FMU state.

Every risky case runs in a child process (tests/fmu_driver.py, tests/native_driver.py): a crash
fails the test with the child's stderr instead of killing pytest. Where the pythonfmu twin and
the native FMU should behave the same, one test runs on both (fixture ``any_dir``); where they
differ by design the expectation says so:

* invalid parameter at fmi2ExitInitializationMode: twin fmi2Fatal (pythonfmu can return nothing
  else there), native fmi2Error, the same message;
* the native FMU checks the FMI 2.0 state table (illegal call -> fmi2Error and a message); the
  twin has no state machine.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fmu_helpers import Fmu
from native_helpers import MODELS, any_dir, native_dir  # noqa: F401
from test_robustness import INIT_CASES, STEP_CASES, _drive, _random_actions, _script

pytestmark = pytest.mark.fmu
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
DRIVER = Path(__file__).with_name("native_driver.py")


def _flavour(folder: Path) -> str:
    return "native" if folder.name == "native" else "python"


def _scenario(native_dir: Path, model: str, scenario: str) -> dict:  # noqa: F811
    proc = subprocess.run([sys.executable, str(DRIVER), str(native_dir / f"{model}.fmu"), scenario],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"the host process died ({proc.returncode}):\n{proc.stderr}"
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result["stderr"] = proc.stderr
    result["status"] = dict((label, status) for label, status in result["calls"])
    return result


@pytest.mark.parametrize("model", MODELS)
def test_validates_with_zero_problems(any_dir, model):  # noqa: F811
    assert validate_fmu(str(any_dir / f"{model}.fmu")) == []


# -- parameters and refused steps (same cases as tests/test_robustness.py) -----------------------
@pytest.fixture(scope="module")
def robustness(any_dir, tmp_path_factory):  # noqa: F811
    tmp = tmp_path_factory.mktemp("native_robustness")
    out = {}
    for fmu in MODELS:
        scripts = [_script(n, s, [["step", 0.0, 1e-3]]) for f, n, s, _ in INIT_CASES if f == fmu]
        scripts += [_script(n, s, a, 2.5e-3 if "stop" in n else None)
                    for f, n, s, a, _ in STEP_CASES if f == fmu]
        for r in _drive(any_dir, fmu, scripts, tmp):
            out[(fmu, r["name"])] = r
    return _flavour(any_dir), out


@pytest.mark.parametrize("fmu, name, start, message", INIT_CASES,
                         ids=[f"{c[0]}-{c[1]}" for c in INIT_CASES])
def test_invalid_parameter_fails_initialization_with_its_name_and_value(robustness, fmu, name, start,
                                                                         message):
    flavour, results = robustness
    r = results[(fmu, name)]
    statuses = dict((c[0], c[1]) for c in r["calls"])
    assert statuses["exit"] == (FATAL if flavour == "python" else ERROR)
    assert any(line.startswith("error:") and "invalid parameter" in line and message in line
               for line in r["log"]), r["log"]


@pytest.mark.parametrize("fmu, name, start, actions, message", STEP_CASES,
                         ids=[f"{c[0]}-{c[1]}" for c in STEP_CASES])
def test_refused_step_is_discarded_with_a_message(robustness, fmu, name, start, actions, message):
    flavour, results = robustness
    r = results[(fmu, name)]
    steps = [c[1] for c in r["calls"] if c[0] == "step"]
    if flavour == "python":
        assert steps[-1] == DISCARD and all(s in (OK, DISCARD) for s in steps)
    else:  # the first refusal puts it in StepFailed, where doStep is an illegal call
        first = steps.index(DISCARD)
        assert set(steps[:first]) <= {OK} and set(steps[first + 1:]) <= {ERROR}
    level = "error:" if flavour == "python" else "discard:"
    assert any(line.startswith(level) and message in line for line in r["log"]), r["log"]


def test_native_refuses_a_step_of_too_many_substeps(native_dir, tmp_path):  # noqa: F811
    script = _script("substeps", {"max_step": 1e-9}, [["step", 0.0, 0.01]])
    (r,) = _drive(native_dir, "Plant", [script], tmp_path)
    assert [c[1] for c in r["calls"] if c[0] == "step"] == [DISCARD]
    assert any("more than 1000000 in one doStep are refused" in line for line in r["log"]), r["log"]


def test_native_checks_the_singularity_at_every_rk4_stage(native_dir, tmp_path):  # noqa: F811
    # theta crosses pi/2 inside the first RK4 substep: refused before the step's end is reached
    script = _script("stage", {"q0.theta": math.pi / 2 - 1e-3, "qd0.theta": 10.0,
                               "max_step": 1.0}, [["step", 0.0, 1e-3]])
    (r,) = _drive(native_dir, "Plant", [script], tmp_path)
    assert [c[1] for c in r["calls"] if c[0] == "step"] == [DISCARD]
    assert any("(an RK4 stage) is at the Euler-angle singularity" in line for line in r["log"])


# -- the FMI 2.0 state table and foreign pointers (native) --------------------------------------
def test_illegal_call_sequences_are_refused_with_a_message(native_dir):  # noqa: F811
    r = _scenario(native_dir, "Plant", "illegal_sequences")
    refused = ["step before initialization", "get in Instantiated", "exit without enter",
               "terminate in Instantiated", "enter twice", "setup in InitializationMode",
               "set an output", "step in InitializationMode",
               "set a fixed parameter after initialization", "get an unknown value reference",
               "cancel step", "directional derivative", "step after terminate"]
    assert {label: r["status"][label] for label in refused} == {label: ERROR for label in refused}
    for label in ("exit", "good step", "terminate", "get after terminate", "reset",
                  "step after reset"):
        assert r["status"][label] == OK, label
    log = "\n".join(r["log"])
    assert "fmi2DoStep: illegal call in state Instantiated (the FMI 2.0 state table allows it " \
           "in: StepComplete)" in log
    assert "q.x is an output (or local): it cannot be set" in log
    assert "base.mass: fixed parameters cannot change after initialization" in log
    assert "value reference 100000 is not a Real variable of Plant" in log
    assert len([line for line in r["log"] if line.startswith("error: logStatusError:")]) == 13


@pytest.mark.parametrize("model", MODELS)
def test_freed_foreign_and_null_pointers_never_crash(native_dir, model):  # noqa: F811
    r = _scenario(native_dir, model, "foreign_pointers")
    for label in ("step on NULL", "enter on a stack pointer", "restore a's state on b",
                  "free a's state on b", "free again", "restore a freed state",
                  "deserialize garbage", "deserialize a damaged state",
                  "deserialize a truncated state", "step after free", "reset after free"):
        assert r["status"][label] == ERROR, label
    assert r["status"]["free"] == OK and r["status"]["other instance still fine"] == OK
    assert "not an instance of this FMU (never instantiated, or already freed)" in r["stderr"]
    assert any("not a live FMU state of this instance" in line for line in r["log"])
    assert any("checksum mismatch" in line for line in r["log"])


def test_after_a_refused_step_only_step_failed_calls_until_a_state_is_restored(native_dir):  # noqa: F811
    r = _scenario(native_dir, "Plant", "step_failed_state")
    assert r["status"]["wrong communication point"] == DISCARD
    assert r["terminated"] == 1 and r["last_successful_time"] == 0.0
    assert r["status"]["step in StepFailed"] == ERROR
    assert r["status"]["get in StepFailed"] == OK
    assert r["status"]["restore"] == OK and r["status"]["step after restore"] == OK


def test_logging_honours_logging_on_and_categories(native_dir):  # noqa: F811
    r = _scenario(native_dir, "Plant", "logging_switches")
    assert r["quiet_lines"] == 0  # loggingOn = false: nothing
    assert r["error_lines"] == 1  # logStatusError only: the refused call is logged
    assert r["status"]["unknown category"] == ERROR
    assert r["after_discard_lines"] == 2  # + the unknown category; the discard is not logged


@pytest.mark.parametrize("model", MODELS)
def test_instances_are_independent_and_reset_gives_the_same_bits(any_dir, model):  # noqa: F811
    if _flavour(any_dir) == "python":
        pytest.skip("the twin's life cycle is tested in tests/test_lifecycle.py")
    r = _scenario(any_dir, model, "instances_and_reset")
    assert r["reset_same_bits"] is True
    assert all(status == OK for _, status in r["calls"])


# -- FMU state (both builds) --------------------------------------------------------------------
@pytest.mark.parametrize("name, inputs", [
    ("Plant", {"u.tau1": 0.3, "u.torque_y": -0.2, "u.force_z": 1.0}),
    ("Controller", {"q_des.th2": 0.2, "q.x": 0.01, "qd.phi": 0.1}),
    ("Trajectory", {}), ("Disturbance", {}),
])
def test_get_set_serialize_state_restores_the_same_bits(any_dir, tmp_path, name, inputs):  # noqa: F811
    f = Fmu(any_dir, name, tmp_path)
    slave = f.instance()
    f.initialize(slave, {"qd0.th1": 0.5} if name == "Plant" else None)
    f.steps(slave, 0, 10, inputs)
    state = slave.getFMUstate()
    first = f.steps(slave, 10, 25, inputs)
    slave.setFMUstate(state)
    np.testing.assert_array_equal(first, f.steps(slave, 10, 25, inputs))
    restored = slave.deSerializeFMUstate(slave.serializeFMUstate(state))
    slave.setFMUstate(restored)
    np.testing.assert_array_equal(first, f.steps(slave, 10, 25, inputs))
    slave.freeFMUstate(state)
    slave.freeFMUstate(restored)
    Fmu.close(slave)


def test_state_saved_before_a_refused_step_revives_the_instance(any_dir, tmp_path):  # noqa: F811
    nan = float("nan")
    actions = [["step", 0.0, 1e-3], ["save"], ["set", {"u.tau1": nan}], ["step", 1e-3, 1e-3],
               ["restore"], ["set", {"u.tau1": 0.1}], ["step", 1e-3, 1e-3], ["get"]]
    (r,) = _drive(any_dir, "Plant", [_script("restore", {}, actions)], tmp_path)
    kinds = [(c[0], c[1]) for c in r["calls"]]
    assert kinds[-5:] == [("step", DISCARD), ("restore", OK), ("set", OK), ("step", OK),
                          ("get", OK)]
    assert r["calls"][-1][2] is True


@pytest.mark.slow
def test_random_and_extreme_inputs_always_give_a_defined_status(native_dir, tmp_path):  # noqa: F811
    # Like tests/test_robustness.py, with the state table: after a discard the native FMU is in
    # StepFailed, where a further doStep or setReal is an illegal call (fmi2Error), never a crash.
    from fmpy import read_model_description
    rng = np.random.default_rng(7)
    tried = 0
    for fmu in MODELS:
        md = read_model_description(str(native_dir / f"{fmu}.fmu"))
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        scripts = [_script(f"random {k}", {}, _random_actions(inputs, rng, 150)) for k in range(3)]
        for r in _drive(native_dir, fmu, scripts, tmp_path):
            failed = False
            for call in r["calls"]:
                if call[0] == "step":
                    assert call[1] in ((ERROR,) if failed else (OK, DISCARD)), (fmu, call)
                    failed = failed or call[1] == DISCARD
                elif call[0] == "set" and failed:  # setReal is not allowed in StepFailed either
                    assert call[1] == ERROR, (fmu, call)
                else:
                    assert call[1] in (OK, WARNING), (fmu, call)
                if call[0] == "get" and not call[2]:
                    assert any("invalid" in line or "not finite" in line for line in r["log"])
                tried += 1
    assert tried > 1000
