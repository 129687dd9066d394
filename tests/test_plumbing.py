"""The FMU plumbing (``fmus/common``) in Python, no FMU built: ``ArraySlave`` and its life-cycle
state machine on a small slave and on the four blocks, the model description it writes, the
FMU state, and the C-host guard of ``embedded``. Fast (the kill set of ``make mutation
SCOPE=plumbing`` with ``tests/test_robustness.py``'s in-process variants, docs/testing.md);
the built FMUs are checked by the integration tier (test_fmus.py, test_lifecycle.py, ...)."""
from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import site
import sys
import types
import uuid
from xml.etree.ElementTree import tostring

import numpy as np
import pytest
from pythonfmu import Fmi2Causality as C
from pythonfmu.enums import Fmi2Status

from fmus.common import embedded
from fmus.common import slave as slave_module
from fmus.common.slave import ALLOWED, ArraySlave, ModelState, StepError
from fmus.common.units import UNITS
from slave_driver import MODULES, slave_class

COORDS = [type("Coordinate", (), {"name": n, "unit": u, "meaning": m})
          for n, u, m in (("x", "m", "position"), ("phi", "rad", "angle"))]


class Toy(ArraySlave):
    """A small slave whose every number is known: inputs a (x, phi) and b; outputs y = k a +
    x (declared to depend on a only), w = x and v = b + offset (scalars: no group, so on every
    input), derived z = 2 x (declared to depend on no input); state x' = a.x, integrated
    exactly (x += h a.x); k and offset Real parameters, label a String and loud a Boolean."""

    feedthrough = True
    dependencies = {"y": ("a",), "z": ()}  # None: declare none

    def declare(self):
        self.add_parameters([_Parameter("k", "1", "gain", 2.0),
                             _Parameter("label", "", "a label", "toy"),
                             _Parameter("loud", "", "a flag", True)])
        self.offset_slot = self.add_real("offset", C.parameter, "m", "offset", 0.5)
        self.add_vector("a", COORDS, C.input, "/s", lambda m: f"rate of the {m}")
        self.add_real("b", C.input, "m", "an input", 1.0)
        self.add_group("y", ("x", "phi"), C.output, ("m/s", "rad/s"), ("y x", "y phi"))
        self.add_real("w", C.output, "m", "the state")
        self.add_real("v", C.output, "m", "b + offset")
        self.add_group("z", ("x",), C.output, ("m",), ("twice the state",), derived=True)
        if self.dependencies is not None:
            self.output_dependencies = dict(self.dependencies)
        self.x = 0.0
        self.derived_calls = 0

    def configure(self):
        p = self.parameters()
        if p["k"] < 0:
            raise ValueError(f"k = {p['k']}: must be >= 0")
        self.k = p["k"]

    def compute_outputs(self):
        self.group("y")[:] = self.k * self.group("a") + self.x
        self.values[self._slots[self.vr("w")]] = self.x
        self.values[self._slots[self.vr("v")]] = self.get("b") + self.get("offset")

    def compute_derived(self):
        self.derived_calls += 1
        self.group("z")[:] = 2 * self.x

    def advance(self, t, h):
        self.x += h * self.group("a")[0]

    def internal_state(self):
        return {"x": self.x}

    def restore_internal_state(self, state):
        self.x = state["x"]

    # test helpers
    def vr(self, name):
        return next(vr for vr, v in self.vars.items() if v.name == name)

    def get(self, name):
        return float(self.values[self._slots[self.vr(name)]])


class _Parameter:
    def __init__(self, name, unit, description, value):
        self.name, self.unit, self.description, self.value = name, unit, description, value


def toy(stop=None, **parameters) -> Toy:
    """A Toy in Step Mode at t = 0 (parameters set in Initialization Mode)."""
    s = Toy(instance_name="toy")
    s.setup_experiment(0.0, stop)
    s.enter_initialization_mode()
    for name, value in parameters.items():
        s.set_real([s.vr(name)], [value])
    s.exit_initialization_mode()
    return s


def logged(s, status=Fmi2Status.error) -> list[str]:
    return [m.msg for m in s.log_queue if m.status == status]


def reals(s, *names):
    return s.get_real([s.vr(n) for n in names])


# -- declaration ---------------------------------------------------------------------------
def test_declaration_puts_every_real_in_one_slot_in_declaration_order():
    s = Toy(instance_name="toy")
    names = ["k", "offset", "a.x", "a.phi", "b", "y.x", "y.phi", "w", "v", "z.x"]
    assert [s.vars[vr].name for vr in sorted(s._slots, key=s._slots.get)] == names
    assert s.values.tolist() == [2.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert s.values.dtype == float
    assert [s._slot_of[s.vr(n)] for n in ("label", "loud")] == [-1, -1]  # not Reals
    assert s._is_parameter.tolist() == [True, True] + [False] * 8
    assert s._settable.tolist() == [True] * 5 + [False] * 5
    assert s._is_derived.tolist() == [False] * 9 + [True]
    view, slots = s._inputs
    assert slots.tolist() == [2, 3, 4] and np.shares_memory(view, s.values)
    assert s._outputs[1].tolist() == [5, 6, 7, 8]  # the derived z is checked when read
    assert np.shares_memory(s.group("a"), s.values) and s.group("y").tolist() == [0.0, 0.0]
    assert (s._units[s.vr("a.x")], s._units[s.vr("a.phi")], s._units[s.vr("k")]) == (
        "m/s", "rad/s", "1")
    assert [s.vars[s.vr(n)].description for n in ("a.x", "a.phi")] == [
        "rate of the position", "rate of the angle"]
    assert s.state == ModelState.INSTANTIATED and not s.initialized
    assert (s.time, s.stop_time) == (0.0, None)


def test_parameters_are_typed_and_read_back():
    s = Toy(instance_name="toy")
    p = s.parameters()
    assert p == {"k": 2.0, "label": "toy", "loud": True, "offset": 0.5}
    assert [type(p[k]) for k in ("k", "label", "loud")] == [float, str, bool]
    causality = {s.vars[s.vr(n)].causality for n in ("label", "loud")}
    assert causality == {C.parameter}


def test_a_unit_outside_the_table_is_refused_and_a_scalar_start_is_broadcast():
    s = Toy(instance_name="toy")
    with pytest.raises(KeyError, match="unit 'furlong' of bad is not in UNITS"):
        s.add_real("bad", C.input, "furlong", "bad")
    s.add_group("g", ("p", "q"), C.input, ("m", ""), ("p", "q"), start=3.0)
    assert s._start[-2:] == [3.0, 3.0] and s._groups["g"] == slice(10, 12)
    assert s._input_slots[-2:] == [10, 11]


def test_blocks_of_slots_are_views_only_when_consecutive():
    values = np.arange(5.0)
    view, slots = slave_module._block(values, [1, 2, 3])
    assert view.tolist() == [1.0, 2.0, 3.0] and np.shares_memory(view, values)
    assert slots.dtype == np.intp
    for gappy in ([0, 2], [2, 1], []):
        view, slots = slave_module._block(values, gappy)
        assert view is None and slots.tolist() == gappy


# -- life cycle ------------------------------------------------------------------------------
#: FMI 2.0.4, section 4.2.4 (state machine of a co-simulation slave), transcribed: the states in
#: which each function may be called.
STANDARD = {
    "fmi2SetupExperiment": {"instantiated"},
    "fmi2EnterInitializationMode": {"instantiated"},
    "fmi2ExitInitializationMode": {"initializationMode"},
    "fmi2DoStep": {"stepComplete"},
    "fmi2Terminate": {"stepComplete", "stepFailed"},
    "fmi2Get": {"initializationMode", "stepComplete", "stepFailed", "terminated", "error"},
    "fmi2Set": {"instantiated", "initializationMode", "stepComplete"},
    "fmi2GetFMUstate": {"instantiated", "initializationMode", "stepComplete", "stepFailed",
                        "terminated", "error"},
    "fmi2SetFMUstate": {"instantiated", "initializationMode", "stepComplete", "stepFailed",
                        "terminated", "error"},
}


@pytest.mark.parametrize("call", sorted(STANDARD))
def test_each_call_is_allowed_exactly_in_the_states_of_the_standard(call):
    s = Toy(instance_name="toy")
    for state in ModelState:
        s.state = state
        s.log_queue.clear()
        assert s._allowed(call) == (state.value in STANDARD[call]), (call, state)
        if state.value not in STANDARD[call]:
            assert logged(s) == [
                f"toy: {call} is not allowed in state {state.value} (FMI 2.0 allows it in: "
                f"{', '.join(sorted(STANDARD[call]))})"]
            with pytest.raises(RuntimeError, match=f"^{call} is not allowed in state "
                                                   f"{state.value}$"):
                s._require(call)
        else:
            assert logged(s) == []
    assert {c: {x.value for x in v} for c, v in ALLOWED.items()} == STANDARD


def test_initialized_means_initialization_mode_was_left():
    s = Toy(instance_name="toy")
    after = {ModelState.STEP_COMPLETE, ModelState.STEP_FAILED, ModelState.TERMINATED,
             ModelState.ERROR}
    for state in ModelState:
        s.state = state
        assert s.initialized == (state in after)


@pytest.mark.parametrize("start, stop", [(math.nan, None), (math.inf, None), (0.0, -1e-9),
                                         (0.0, math.nan), (0.0, math.inf), (1.0, 0.5)])
def test_setup_experiment_refuses_times_that_are_not_an_interval(start, stop):
    s = Toy(instance_name="toy")
    with pytest.raises(ValueError, match="need finite times with stopTime >= startTime"):
        s.setup_experiment(start, stop)
    assert logged(s) == [f"toy: fmi2SetupExperiment: startTime = {start!r}, stopTime = "
                         f"{stop!r}: need finite times with stopTime >= startTime"]


def test_setup_experiment_keeps_the_times():
    s = Toy(instance_name="toy")
    s.setup_experiment(2, 2)  # a zero-length experiment is an interval
    assert (s.time, s.stop_time) == (2.0, 2.0) and type(s.time) is float
    assert type(s.stop_time) is float
    s = Toy(instance_name="toy")
    s.setup_experiment(-1.5)
    assert (s.time, s.stop_time) == (-1.5, None)
    assert s.state == ModelState.INSTANTIATED
    s.enter_initialization_mode()
    assert s.state == ModelState.INITIALIZATION_MODE
    with pytest.raises(RuntimeError):
        s.setup_experiment(0.0)


def test_outputs_in_initialization_mode_follow_what_is_set_so_far():
    s = Toy(instance_name="toy")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.set_real([s.vr("k"), s.vr("a.x"), s.vr("a.phi")], [3.0, 1.0, -2.0])
    assert reals(s, "y.x", "y.phi", "v") == [3.0, -6.0, 1.5]
    s.set_real([s.vr("k")], [-1.0])  # not valid (yet): the outputs stay, a warning says why
    s.set_real([s.vr("b")], [7.0])
    assert reals(s, "y.x", "v") == [3.0, 1.5]
    assert logged(s, Fmi2Status.warning) == [
        "toy: outputs not computable yet in Initialization Mode: k = -1.0: must be >= 0"]
    with pytest.raises(ValueError, match="k = -1.0"):
        s.exit_initialization_mode()
    assert s.state == ModelState.ERROR
    assert logged(s) == ["toy: invalid parameter: k = -1.0: must be >= 0"]


def test_diagnostics_in_initialization_mode_follow_what_is_set_so_far():
    s = Toy(instance_name="toy")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    reals(s, "z.x")
    s.set_real([s.vr("b")], [3.0])
    reals(s, "z.x")
    assert s.derived_calls == 2  # each read in Initialization Mode: the parameters may change


class Diagnosed(Toy):
    """The Toy with a derived vector output."""

    def declare(self):
        super().declare()
        self.add_vector("r", COORDS, C.output, "", lambda m: f"rest {m}", derived=True)


def test_a_derived_vector_is_derived():
    s = Diagnosed(instance_name="d")
    assert s._is_derived.tolist() == [False] * 9 + [True] * 3
    assert s._outputs[1].tolist() == [5, 6, 7, 8]


def test_leaving_initialization_mode_computes_the_outputs_once():
    s = toy(k=4.0)
    assert s.state == ModelState.STEP_COMPLETE and s.initialized
    assert s._dirty is False and s._derived_stale is True
    s.k = 0.0  # not recomputed at the next read: nothing changed since the exit
    assert reals(s, "y.x", "v") == [0.0, 1.5]
    s.set_real([s.vr("a.x")], [1.0])
    assert reals(s, "y.x") == [0.0]  # recomputed now (with the changed k)
    assert s._dirty is False


def test_terminate_is_refused_outside_step_mode_without_raising():
    s = Toy(instance_name="toy")
    s.terminate()
    assert s.state == ModelState.INSTANTIATED
    assert logged(s)[0].startswith("toy: fmi2Terminate is not allowed in state instantiated")
    s = toy()
    s.terminate()
    assert s.state == ModelState.TERMINATED and logged(s) == []
    s = toy()
    s.state = ModelState.STEP_FAILED
    s.terminate()
    assert s.state == ModelState.TERMINATED


# -- stepping --------------------------------------------------------------------------------
def test_the_time_is_base_plus_n_steps_without_drift():
    s = toy()
    for k in range(1000):
        assert s.do_step(k * 1e-3, 1e-3), logged(s)
    assert s.time == 1.0 and s._clock == [0.0, 1e-3, 1000]  # a running sum gives 1.0000000000000007
    assert s.do_step(1.0, 0.25) and s._clock == [1.0, 0.25, 1] and s.time == 1.25
    assert s.do_step(1.25, 0.25) and s.time == 1.5 and s._clock == [1.0, 0.25, 2]
    s.time = 1.5 + 5e-10  # a communication point within the tolerance of the expected one
    assert s.do_step(1.5 + 5e-10, 0.25) and s._clock == [1.5 + 5e-10, 0.25, 1]


def test_a_step_advances_the_state_and_feedthrough_outputs_wait_for_the_new_inputs():
    s = toy(k=2.0)
    s.set_real([s.vr("a.x")], [3.0])
    assert s.do_step(0.0, 0.5)
    assert s.x == 1.5 and s.time == 0.5 and s._dirty and s._derived_stale
    assert s.get("w") == 0.0  # not yet recomputed
    s.set_real([s.vr("a.x")], [1.0])
    assert reals(s, "y.x", "w") == [2.0 + 1.5, 1.5]


class Lagging(Toy):
    """The Toy without direct feedthrough: outputs are computed at the end of each step."""
    feedthrough = False


def test_without_feedthrough_the_outputs_are_computed_and_checked_in_the_step():
    s = Lagging(instance_name="lag")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    s.set_real([s.vr("a.x"), s.vr("a.phi")], [2.0, 1.0])
    assert s.do_step(0.0, 0.25)
    assert s.get("w") == 0.5 and s.get("y.x") == 2.0 * 2.0 + 0.5
    s.k = math.inf
    assert not s.do_step(0.25, 0.25)
    assert logged(s) == ["lag: doStep at t = 0.25: y.x = inf is not finite"]
    assert s.state == ModelState.STEP_FAILED


@pytest.mark.parametrize("t, h, message", [
    (0.0, 0.0, "communicationStepSize = 0.0: must be a finite number > 0 s"),
    (0.0, -1.0, "communicationStepSize = -1.0: must be a finite number > 0 s"),
    (0.0, math.inf, "communicationStepSize = inf: must be a finite number > 0 s"),
    (2e-9, 0.1, "currentCommunicationPoint = 2e-09 s, expected 0.0 s (the end of the "
                "previous step)"),
    (-2e-9, 0.1, "currentCommunicationPoint = -2e-09 s, expected 0.0 s"),
    (0.0, 1.0 + 2e-9, "step to 1.000000002 s passes the stop time 1.0 s"),
])
def test_a_refused_step_request_changes_nothing(t, h, message):
    s = toy(stop=1.0)
    s.set_real([s.vr("a.x")], [1.0])
    assert not s.do_step(t, h)
    assert len(logged(s)) == 1 and logged(s)[0].startswith(f"toy: doStep at t = {t!r}: ")
    assert message in logged(s)[0]
    assert s.state == ModelState.STEP_COMPLETE  # a refused request is not a failed step
    assert (s.time, s.x, s._clock) == (0.0, 0.0, [0.0, 0.0, 0])


def test_the_tolerances_on_time_are_relative_to_the_time():
    s = toy(stop=1.0)
    assert s.do_step(5e-10, 1.0)  # within 1e-9 of the expected point and of the stop time
    s = toy(stop=1.0)
    assert s.do_step(1e-9, 1.0 - 1e-9)  # exactly at the tolerance: still accepted
    s = toy(stop=1.0)
    assert 0.0 + (1.0 + 1e-9) == 1.0 + 1e-9 and s.do_step(0.0, 1.0 + 1e-9)  # ends exactly at it
    s = toy()
    s.time = s._clock[0] = 1000.0
    assert s.do_step(1000.0 + 5e-7, 1.0)  # 1e-9 x 1000 s
    s.time = 2000.0
    assert not s.do_step(2000.0 + 3e-6, 1.0)


def test_a_failing_step_keeps_the_last_good_state_and_names_the_error():
    s = toy()
    assert s.do_step(0.0, 0.5)
    s.set_real([s.vr("a.x")], [1.0])
    s.advance = lambda t, h: 1 / 0
    assert not s.do_step(0.5, 0.5)
    (message,) = logged(s)
    assert message.startswith("toy: doStep at t = 0.5 failed: ZeroDivisionError: division by "
                              "zero\nTraceback")
    assert s.state == ModelState.STEP_FAILED and s.time == 0.5 and s._clock == [0.0, 0.5, 1]
    assert not s.do_step(0.5, 0.5)  # only get, terminate or a state restore from here


def test_a_step_error_of_the_model_is_logged_as_such():
    s = toy()

    def refuse(t, h):
        raise StepError("the motion is not resolved")
    s.advance = refuse
    assert not s.do_step(0.0, 0.5)
    assert logged(s) == ["toy: doStep at t = 0.0: the motion is not resolved"]
    assert s.state == ModelState.STEP_FAILED


def test_non_finite_inputs_are_named_first_bad_first():
    s = toy()
    s.set_real([s.vr("a.phi"), s.vr("b")], [math.nan, math.inf])
    assert not s.do_step(0.0, 0.5)
    assert logged(s) == ["toy: doStep at t = 0.0: input a.phi = nan is not finite"]
    s = Gappy(instance_name="gappy")  # inputs in two blocks: no view, the slots are read
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    assert s._inputs[0] is None
    s.set_real([s.vr("late")], [-math.inf])
    assert not s.do_step(0.0, 0.5)
    assert logged(s) == ["gappy: doStep at t = 0.0: input late = -inf is not finite"]


class Gappy(Toy):
    """The Toy with one more input declared after the outputs."""

    def declare(self):
        super().declare()
        self.add_real("late", C.input, "m", "a late input")


def test_invalid_feedthrough_outputs_are_reported_once_and_block_the_step():
    s = toy()
    s.set_real([s.vr("a.x")], [math.nan])
    reals(s, "y.x")
    assert logged(s) == ["toy: outputs at t = 0.0 are invalid: y.x = nan is not finite"]
    reals(s, "y.x")
    assert len(logged(s)) == 1  # not recomputed: nothing changed
    assert not s.do_step(0.0, 0.5)
    assert logged(s)[-1] == ("toy: doStep at t = 0.0: outputs at t = 0.0 are invalid: y.x = nan "
                             "is not finite")
    assert s.state == ModelState.STEP_COMPLETE
    s.set_real([s.vr("a.x")], [1.0])  # a new input clears it
    assert s._bad_outputs is None and reals(s, "y.x") == [2.0]
    assert s.do_step(0.0, 0.5)


def test_diagnostics_are_computed_only_when_read_and_once_per_state():
    s = toy()
    s.set_real([s.vr("a.x")], [2.0])
    reals(s, "y.x", "w")
    assert s.derived_calls == 0
    assert reals(s, "z.x") == [0.0] and reals(s, "w", "z.x") == [0.0, 0.0]
    assert s.derived_calls == 1
    s.do_step(0.0, 0.5)
    assert reals(s, "z.x") == [2.0] and s.derived_calls == 2
    s.compute_derived = lambda: 1 / 0
    s.do_step(0.5, 0.5)
    reals(s, "z.x")
    assert logged(s) == ["toy: diagnostics at t = 1.0 are invalid: division by zero"]
    assert s._derived_stale


# -- get and set -----------------------------------------------------------------------------
def test_value_references_are_validated_and_cached():
    s = toy()
    for bad in (99, len(s.vars), -1, s.vr("label")):
        with pytest.raises(ValueError, match=f"value reference {bad} is not a Real variable "
                                             "of Toy"):
            s.get_real([s.vr("w"), bad])
    assert logged(s)[-1] == f"toy: value reference {s.vr('label')} is not a Real variable of Toy"
    hit = s._slots_of([s.vr("k"), s.vr("w")])
    assert hit is s._slots_of((s.vr("k"), s.vr("w")))
    assert hit[0].tolist() == [0, 7] and hit[1:] == (True, False)
    assert s._slots_of([s.vr("z.x")])[1:] == (False, True)
    assert s._slots_of([s.vr("w")])[1:] == (False, False)


def test_outputs_are_never_set_and_parameters_only_before_the_end_of_initialization():
    s = Toy(instance_name="toy")
    s.set_real([s.vr("k"), s.vr("b")], [5.0, 6.0])  # Instantiated: inputs and parameters
    assert (s.get("k"), s.get("b")) == (5.0, 6.0)
    with pytest.raises(ValueError, match=r"^y\.phi, w: outputs cannot be set \(only inputs and "
                                         r"parameters\)$"):
        s.set_real([s.vr("a.x"), s.vr("y.phi"), s.vr("w")], [9.0, 1.0, 1.0])
    assert s.get("a.x") == 0.0  # nothing of the call applied
    s = toy()
    with pytest.raises(ValueError, match="^k, offset: fixed parameters cannot change after "
                                         "initialization$"):
        s.set_real([s.vr("b"), s.vr("k"), s.vr("offset")], [9.0, 1.0, 1.0])
    assert (s.get("b"), s.get("k")) == (1.0, 2.0)
    assert logged(s) == ["toy: k, offset: fixed parameters cannot change after initialization"]
    for setter, name, value in ((s.set_string, "label", "x"), (s.set_boolean, "loud", False)):
        with pytest.raises(ValueError, match=f"^{name}: fixed parameters cannot change"):
            setter([s.vr(name)], [value])
    assert (s.discrete("label"), s.discrete("loud")) == ("toy", True)
    assert (s.get_string([s.vr("label")]), s.get_boolean([s.vr("loud")])) == (["toy"], [True])


def test_discrete_parameters_take_their_type_when_set():
    s = Toy(instance_name="toy")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.set_boolean([s.vr("loud")], [0])
    s.set_string([s.vr("label")], ["other"])
    assert s.discrete("loud") is False and s.discrete("label") == "other"
    assert s.parameters()["loud"] is False
    s.state = ModelState.STEP_FAILED  # fmi2Set is not allowed after a discarded step
    for call in (lambda: s.set_real([s.vr("b")], [1.0]),
                 lambda: s.set_string([s.vr("label")], ["x"]),
                 lambda: s.set_boolean([s.vr("loud")], [True])):
        with pytest.raises(RuntimeError, match="fmi2Set is not allowed in state stepFailed"):
            call()
    s.state = ModelState.INSTANTIATED  # nor fmi2Get before initialization
    for call in (lambda: s.get_real([s.vr("b")]), lambda: s.get_string([s.vr("label")]),
                 lambda: s.get_boolean([s.vr("loud")])):
        with pytest.raises(RuntimeError, match="fmi2Get is not allowed in state instantiated"):
            call()


# -- FMU state -------------------------------------------------------------------------------
def test_a_saved_state_restores_variables_time_clock_and_internal_state():
    s = toy(stop=10.0)
    s.set_real([s.vr("a.x")], [2.0])
    s.do_step(0.0, 0.5)
    state = s._get_fmu_state()
    assert set(state) == {"model", "values", "discrete", "time", "clock", "stop_time",
                          "state", "dirty", "internal"}
    assert (state["model"], state["time"], state["clock"], state["stop_time"], state["state"],
            state["dirty"], state["internal"]) == ("Toy", 0.5, [0.0, 0.5, 1], 10.0,
                                                   "stepComplete", True, {"x": 1.0})
    state = Toy._fmu_state_from_bytes(Toy._fmu_state_to_bytes(state))  # serialized and back
    expected = reals(s, "y.x", "w", "z.x")
    s.do_step(0.5, 0.5)
    s.set_real([s.vr("a.x")], [-4.0])
    s.do_step(1.0, 0.5)
    s.state = ModelState.STEP_FAILED
    s.k = 0.0
    s._set_fmu_state(state)
    assert (s.time, s._clock, s.stop_time, s.state, s.x) == (0.5, [0.0, 0.5, 1], 10.0,
                                                            ModelState.STEP_COMPLETE, 1.0)
    assert s.k == 2.0  # configured again from the restored parameters
    assert s._dirty and s._derived_stale
    s.set_real([s.vr("a.x")], [2.0])
    assert reals(s, "y.x", "w", "z.x") == expected
    assert s.do_step(0.5, 0.5) and s._clock == [0.0, 0.5, 2]


def test_a_state_from_before_initialization_is_not_configured():
    s = Toy(instance_name="toy")
    s.set_real([s.vr("k")], [-1.0])  # invalid, but nothing checks it before the exit
    early = s._get_fmu_state()
    s = toy()
    s._set_fmu_state(early)
    assert s.state == ModelState.INSTANTIATED and s.get("k") == -1.0
    assert s.discrete("label") == "toy"


@pytest.mark.parametrize("state, it_is", [({"model": "Plant", "values": []}, "'Plant'"),
                                          ([1, 2], "[1, 2]"), ({"values": []}, "None")])
def test_a_state_of_another_fmu_is_refused(state, it_is):
    s = toy()
    with pytest.raises(ValueError, match="fmi2SetFMUstate: not a state of Toy"):
        s._set_fmu_state(state)
    assert logged(s) == [f"toy: fmi2SetFMUstate: not a state of Toy (it is of {it_is})"]


def test_a_damaged_state_is_refused_and_the_instance_kept_as_it_was():
    s = toy()
    s.set_real([s.vr("a.x")], [2.0])
    s.do_step(0.0, 0.5)
    before = s._get_fmu_state()
    bad = dict(before, values=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"not a state of this FMU \(ValueError: 3 values, "
                                         r"this FMU has 10\)"):
        s._set_fmu_state(bad)
    assert s._get_fmu_state() == before
    bad = dict(before, state="running", values=[0.0] * 10, time=7.0)
    with pytest.raises(ValueError, match="not a state of this FMU"):
        s._set_fmu_state(bad)
    assert s._get_fmu_state() == before and s.get("b") == 1.0


@pytest.mark.parametrize("data, message", [
    (b"\xff{", "2 bytes are not a serialized state of this FMU (UnicodeDecodeError at byte 0)"),
    (b'{"values": [1,', "14 bytes are not a serialized state of this FMU (JSONDecodeError at "
                        "byte 14)"),
    (b"[1, 2]", "the bytes are not a serialized FMU state"),
    (b'{"model": "Toy"}', "the bytes are not a serialized FMU state"),
])
def test_bytes_that_are_no_serialized_state_are_refused(data, message):
    with pytest.raises(ValueError) as info:
        Toy._fmu_state_from_bytes(data)
    assert str(info.value) == f"fmi2DeSerializeFMUstate: {message}"
    assert info.value.__cause__ is None  # the decoder's traceback is not the host's business
    assert info.value.__suppress_context__ or info.value.__context__ is None


def test_serialized_state_is_utf8_json():
    state = {"model": "Toy", "values": [0.1, 1e300], "label": "é"}
    data = Toy._fmu_state_to_bytes(state)
    assert data == json.dumps(state).encode("utf-8")
    assert Toy._fmu_state_from_bytes(bytearray(data)) == state


# -- model description -----------------------------------------------------------------------
def _description(s):
    root = s.to_xml()
    variables = root.find("ModelVariables")
    index = {v.get("name"): i + 1 for i, v in enumerate(variables)}
    return root, variables, index


def test_the_model_description_has_units_and_their_si_definitions():
    s = Toy(instance_name="toy")
    root, variables, index = _description(s)
    assert s._describing is False and s.state == ModelState.INSTANTIATED
    assert "generationDateAndTime" not in root.attrib
    for element in variables:
        real = element.find("Real")
        if real is None:
            continue
        unit = s._units[int(element.get("valueReference"))]
        assert real.get("unit") == (unit or None), element.get("name")
    names = [child.tag for child in root]
    assert names.index("UnitDefinitions") == names.index("CoSimulation") + 1
    units = root.find("UnitDefinitions")
    assert [u.get("name") for u in units] == ["1", "m", "m/s", "rad/s"]
    assert {u.tag for u in units} == {"Unit"} and {u[0].tag for u in units} == {"BaseUnit"}
    for u in units:
        assert u.find("BaseUnit").attrib == {k: str(v) for k, v in UNITS[u.get("name")].items()}
    assert units[2].find("BaseUnit").attrib == {"m": "1", "s": "-1"}
    start = {v.get("name"): v.find("Real").get("start") for v in variables
             if v.find("Real") is not None}
    assert (start["k"], start["b"], start["offset"]) == ("2.0", "1.0", "0.5")  # repr: reads back
    kinds = {v.get("name"): (v.get("variability"), v.get("initial")) for v in variables}
    assert (kinds["k"], kinds["a.x"], kinds["w"]) == (("fixed", "exact"), ("continuous", None),
                                                      ("continuous", "calculated"))
    discrete = {v.get("name"): (v.get("causality"), v.get("variability"), v[0].tag,
                                v[0].get("start")) for v in variables if v.find("Real") is None}
    assert discrete == {"label": ("parameter", "fixed", "String", "toy"),
                        "loud": ("parameter", "fixed", "Boolean", "true")}


def test_the_model_structure_declares_each_output_dependency():
    root, variables, i = _description(Toy(instance_name="toy"))
    structure = root.find("ModelStructure")
    assert [c.tag for c in structure] == ["Outputs", "InitialUnknowns"]
    inputs = [i["a.x"], i["a.phi"], i["b"]]
    parameters = [i["k"], i["label"], i["loud"], i["offset"]]
    expected = {"y.x": inputs[:2], "y.phi": inputs[:2], "w": inputs, "v": inputs, "z.x": []}
    for tag, extra in (("Outputs", []), ("InitialUnknowns", parameters)):
        assert {u.tag for u in structure.find(tag)} == {"Unknown"}
        got = {u.get("index"): u.get("dependencies") for u in structure.find(tag)}
        assert got == {str(i[n]): " ".join(map(str, extra + d)) for n, d in expected.items()}
    root, variables, i = _description(Lagging(instance_name="lag"))  # no feedthrough
    structure = root.find("ModelStructure")
    assert {u.get("dependencies") for u in structure.find("Outputs")} == {""}
    assert {u.get("dependencies") for u in structure.find("InitialUnknowns")} == {
        " ".join(str(i[n]) for n in ("k", "label", "loud", "offset"))}


class Undeclared(Toy):
    """The Toy without ``output_dependencies``: every output on every input."""

    dependencies = None


def test_undeclared_dependencies_of_a_feedthrough_slave_are_all_inputs():
    root, variables, i = _description(Undeclared(instance_name="u"))
    inputs = " ".join(str(i[n]) for n in ("a.x", "a.phi", "b"))
    assert {u.get("dependencies") for u in root.find("ModelStructure").find("Outputs")} == {
        inputs}


class Retold(Toy):
    """The Toy with another model description text."""
    description = "another text"


class Silent(ArraySlave):
    """Parameters only: no outputs, so no ModelStructure entries."""

    def declare(self):
        self.add_real("p", C.parameter, "m", "a parameter", 1.0)


def test_without_outputs_the_model_structure_stays_empty():
    root = Silent(instance_name="silent").to_xml()
    assert list(root.find("ModelStructure")) == []


def test_the_guid_is_a_digest_of_the_description():
    a, b = Toy(instance_name="a").to_xml(), Toy(instance_name="b").to_xml()
    assert a.get("guid") == b.get("guid") and a.get("guid").startswith("{")
    assert tostring(a) == tostring(b)
    assert Retold(instance_name="c").to_xml().get("guid") != a.get("guid")
    root = Toy(instance_name="d").to_xml()
    guid = root.get("guid")
    root.set("guid", "{00000000-0000-0000-0000-000000000000}")
    digest = hashlib.sha256(tostring(root)).hexdigest()
    assert guid == "{%s}" % uuid.uuid5(slave_module.GUID_NAMESPACE, digest)


# -- the four blocks -------------------------------------------------------------------------
@pytest.mark.parametrize("identifier", sorted(MODULES))
def test_each_block_declares_units_and_outputs_from_its_parameters(identifier):
    s = slave_class(identifier)(instance_name=identifier)
    root = s.to_xml()
    reals_ = [v for v in root.find("ModelVariables") if v.find("Real") is not None]
    assert reals_ and all(v.find("Real").get("unit") in UNITS for v in reals_)
    assert all(v.get("description") for v in root.find("ModelVariables"))
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    outputs = [vr for vr, v in s.vars.items() if v.causality == C.output]
    assert all(math.isfinite(x) for x in s.get_real(outputs))
    assert s.do_step(0.0, 1e-3) and s.time == 1e-3


# -- embedded: the guard of the staged scripts -----------------------------------------------
class _Recorder:
    """A C function stand-in: records its calls and returns ``status``."""

    def __init__(self, calls, status):
        self.calls, self.status = calls, status
        self.argtypes = self.restype = "unset"

    def __call__(self, *args):
        self.calls.append(("atexit", args, self.argtypes, self.restype))
        return self.status


def _fake_cdll(monkeypatch, status=0, load_error=None):
    """ctypes.CDLL stand-in: the FMU library (``finalizePythonInterpreter``) or libc
    (``__cxa_atexit``); returns the list of what was called."""
    calls = []

    def cdll(name, mode=0):
        calls.append(("load", name, mode))
        if name is not None and load_error:
            raise load_error
        library = types.SimpleNamespace()
        library.finalizePythonInterpreter = FINALIZE
        setattr(library, "__cxa_atexit", _Recorder(calls, status))
        return library
    monkeypatch.setattr(embedded.ctypes, "CDLL", cdll)
    monkeypatch.setattr(embedded, "_GUARDED", set())
    return calls


FINALIZE = ctypes.CFUNCTYPE(None)(lambda: None)


def test_the_exit_guard_registers_the_library_finalizer_once(monkeypatch, tmp_path):
    calls = _fake_cdll(monkeypatch)
    script = str(tmp_path / "resources" / "plant.py")
    so = str(tmp_path / "binaries" / "linux64" / "Plant.so")
    assert embedded.register_exit_guard("Plant", script)
    load, libc, atexit = calls
    assert load == ("load", so, os.RTLD_NOW | os.RTLD_NOLOAD | os.RTLD_NODELETE)
    assert libc == ("load", None, 0)
    assert atexit[0] == "atexit" and atexit[1][1:] == (None, None)
    assert atexit[1][0].value == ctypes.cast(FINALIZE, ctypes.c_void_p).value is not None
    assert atexit[2:] == ([ctypes.c_void_p] * 3, ctypes.c_int)  # int (*)(void *, ...)
    assert embedded._GUARDED == {so}
    assert not embedded.register_exit_guard("Plant", script)  # once per library and process
    assert len(calls) == 3


@pytest.mark.parametrize("error", [OSError("not loaded"), AttributeError("no symbol")])
def test_the_exit_guard_does_nothing_without_the_loaded_library(monkeypatch, tmp_path, error):
    _fake_cdll(monkeypatch, load_error=error)
    assert not embedded.register_exit_guard("Plant", str(tmp_path / "resources" / "p.py"))
    assert embedded._GUARDED == set()


def test_the_exit_guard_does_nothing_when_registering_fails_or_off_linux(monkeypatch, tmp_path):
    script = str(tmp_path / "resources" / "p.py")
    _fake_cdll(monkeypatch, status=1)
    assert not embedded.register_exit_guard("Plant", script) and embedded._GUARDED == set()
    calls = _fake_cdll(monkeypatch)
    monkeypatch.setattr(embedded.sys, "platform", "darwin")
    assert not embedded.register_exit_guard("Plant", script) and calls == []
    assert not embedded.register_exit_guard("Plant", None)


def test_library_path_is_beside_the_resources_folder(tmp_path, monkeypatch):
    assert embedded.library_path("Plant", None) is None
    assert embedded.library_path("Plant", "") is None
    monkeypatch.chdir(tmp_path)
    assert embedded.library_path("Ctl", "resources/c.py") == str(
        tmp_path / "binaries" / "linux64" / "Ctl.so")


def test_the_guard_registers_its_own_library(monkeypatch):
    calls = []
    monkeypatch.setattr(embedded, "register_exit_guard", lambda *a: calls.append(a))
    with embedded.guard("Trajectory", {"__file__": "/f/resources/t.py"}):
        pass
    assert calls == [("Trajectory", "/f/resources/t.py")]


def test_the_guard_reports_an_import_error_and_re_raises_it(monkeypatch, capsys):
    monkeypatch.setattr(embedded, "register_exit_guard", lambda *a: 1 / 0)  # never stops an FMU
    g = embedded.guard("Plant", {"__file__": "/x/resources/plant.py"})
    assert (g.identifier, g.script) == ("Plant", "/x/resources/plant.py")
    with pytest.raises(ModuleNotFoundError):
        with g as entered:
            assert entered is g
            raise ModuleNotFoundError("No module named 'pinocchio'", name="pinocchio")
    err = capsys.readouterr().err
    assert err.startswith("Plant.fmu: cannot load its Python code: ModuleNotFoundError: No module "
                          "named 'pinocchio'\n")
    with pytest.raises(KeyError):
        with embedded.guard("Plant", {}):
            raise KeyError("not an import error")
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(embedded, "report_import_error", lambda *a: 1 / 0)
    with pytest.raises(ImportError):  # a failing report does not hide the import error
        with embedded.guard("Plant", {}):
            raise ImportError("x")


@pytest.mark.parametrize("name, hint", [
    ("pinocchio", " ('pinocchio' is missing: pip install pin)."),
    ("numpy.linalg", " ('numpy.linalg' is missing: pip install numpy)."),
    ("scipy", "."), (None, "."),
])
def test_the_import_report_names_what_is_missing_and_where_it_looked(monkeypatch, capsys, name,
                                                                      hint):
    monkeypatch.delenv("PYTHONPATH", raising=False)
    embedded.report_import_error("Plant", ImportError("boom", name=name))
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "Plant.fmu: cannot load its Python code: ImportError: boom"
    assert lines[1] == (f"  This FMU runs in the Python interpreter of the host process: Python "
                        f"{sys.version.split()[0]}, sys.prefix = {sys.prefix}, sys.executable "
                        f"= {sys.executable}")
    assert lines[2] == "  site-packages = " + os.pathsep.join(embedded._site_packages())
    assert lines[3] == "  It needs numpy and pin (pinocchio) importable there" + hint
    assert lines[4] == (
        "  To use a virtual environment that has them, start the tool with <venv>/bin first on "
        "PATH, or with PYTHONEXECUTABLE=<venv>/bin/python (PYTHONPATH alone skips the .pth files "
        "that make pinocchio importable); see 'C hosts' in docs/fmus.md.") and len(lines) == 5


def test_the_import_report_shows_pythonpath_and_works_without_sys_stderr(monkeypatch, capfd):
    monkeypatch.setenv("PYTHONPATH", "/some/where")
    monkeypatch.setattr(embedded.sys, "executable", "")
    monkeypatch.setattr(embedded.sys, "stderr", None)  # an embedded interpreter may have none
    embedded.report_import_error("Ctl", ImportError("bad \udcff byte"))  # not encodable
    lines = capfd.readouterr().err.splitlines()
    assert lines[0] == "Ctl.fmu: cannot load its Python code: ImportError: bad ? byte"
    assert lines[1].endswith("sys.executable = (none)")
    assert lines[2].endswith(", PYTHONPATH = /some/where")


def test_site_packages_are_the_interpreters_or_unknown(monkeypatch):
    assert embedded._site_packages() == list(site.getsitepackages())
    monkeypatch.setattr(site, "getsitepackages", lambda: 1 / 0)
    assert embedded._site_packages() == ["(unknown)"]


@pytest.mark.parametrize("text, message", [
    ('"""Doc."""\nX = 1\n', "Plant: the slave script has no top-level import to guard"),
    ("from __future__ import annotations\n", "Plant: the slave script has no top-level import"),
])
def test_a_script_without_imports_is_refused(text, message):
    with pytest.raises(ValueError, match=message):
        embedded.wrap_script(text, "Plant", "fmucommon_x")


@pytest.mark.parametrize("text, block", [
    ("import a\n \t\nimport b\nX = 1\n", 3),  # a whitespace-only line is not a statement
    ("import a\n\t\nimport b\nX = 1\n", 3),
    ("from x import (\n    a,\n    b)\nY = 1\n", 2),  # up to the last line inside (
    ("from x import (\n    a,\n    )\nY = 1\n", 3),  # an indented closing line
])
def test_wrap_script_takes_the_whole_import_block(text, block):
    lines = text.splitlines(keepends=True)
    wrapped = embedded.wrap_script(text, "P", "c").splitlines(keepends=True)
    assert wrapped[2:2 + block] == ["    " + l if l.strip() else l for l in lines[:block]]
    assert wrapped[2 + block:] == lines[block:]


def test_wrap_script_leaves_future_imports_and_what_follows_the_block():
    text = ("from __future__ import annotations\n"
            "import os\n"
            "from x import (a,\n"
            "               b)\n"
            "Y = (\n"
            "    1)\n"
            "import late\n")
    wrapped = embedded.wrap_script(text, "Ctl", "fmucommon_y")
    assert wrapped == ("from __future__ import annotations\n"
                       "from fmucommon_y.embedded import guard as _fmu_guard  # docs/fmus.md, "
                       "C hosts\n"
                       "with _fmu_guard('Ctl', globals()):\n"
                       "    import os\n"
                       "    from x import (a,\n"
                       "               b)\n"  # inside the parentheses: any indentation
                       "Y = (\n"
                       "    1)\n"
                       "import late\n")
    compile(wrapped, "staged", "exec")


def test_the_guard_does_nothing_where_the_fmu_library_is_not_loaded(tmp_path):
    # as here (pytest) or in build_fmus: the script imported as a plain module
    fake = tmp_path / "resources" / "script.py"
    assert not embedded.register_exit_guard("Plant", str(fake))
    assert embedded.library_path("Plant", str(fake)) == str(
        tmp_path / "binaries" / "linux64" / "Plant.so")


def test_wrap_script_indents_the_import_block_only():
    text = ('"""Doc."""\nimport numpy as np\nfrom a import (\n    b,\n    c,\n)\n\n'
            '# comment\nfrom d import e\n\nX = 1\n\n\nclass K:\n    import os\n')
    wrapped = embedded.wrap_script(text, "Plant", "fmucommon_x")
    assert wrapped == (
        '"""Doc."""\n'
        'from fmucommon_x.embedded import guard as _fmu_guard  # docs/fmus.md, C hosts\n'
        "with _fmu_guard('Plant', globals()):\n"
        '    import numpy as np\n    from a import (\n        b,\n        c,\n    )\n\n'
        '    # comment\n    from d import e\n\nX = 1\n\n\nclass K:\n    import os\n')
    compile(wrapped, "staged", "exec")
