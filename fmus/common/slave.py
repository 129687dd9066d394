"""``ArraySlave``: a generic, array-backed pythonfmu co-simulation slave (FMI 2.0).

A block's wrapper only declares its variables (grouped by causality, in one fixed order) and
calls the core in three hooks: ``configure`` (parameters -> core objects, at the end of
initialization), ``compute_outputs`` and ``advance`` (one communication step). This class adds
what pythonfmu leaves out and the standard asks for:

* units and a UnitDefinitions section, a deterministic GUID and no build timestamp (so a build is
  reproducible), ModelStructure with Outputs and InitialUnknowns and their real dependencies;
* all Real variables in one numpy array with batched get/set (value reference -> slot);
* doStep argument checks (expected communication point, step > 0, not past the stop time),
  non-finite input checks, and a transactional step: a failed step keeps the last good state;
* complete FMU state (variables and internal state such as the integrator state) for
  fmi2Get/SetFMUstate and serialization;
* one explicit life-cycle state (``ModelState``, as Reference-FMUs' ModelState), checked on
  every call against the FMI 2.0 co-simulation state machine (``ALLOWED``): a call the standard
  does not allow in the current state is refused with a logged error naming call and state.

Status mapping (pythonfmu can express only these): a check that fails in ``do_step`` logs an
fmi2Error message and returns False, which pythonfmu reports as fmi2Discard; an invalid parameter
at ``exit_initialization_mode`` logs the message and raises, which pythonfmu reports as
fmi2Fatal (the instance must then be freed). See docs/fmus.md.

Log messages (``self.log(message, status)``) carry the category of their status
(``logStatusWarning``, ``logStatusError``, ...; ``LOG_CATEGORIES``, declared in the model
description); pythonfmu's C layer passes a message to the host only if logging is on and, after
fmi2SetDebugLogging with categories, only if its category is one of them. ``log`` refuses a
category the model description does not declare, so every message stays selectable.
"""
from __future__ import annotations

import enum
import hashlib
import json
import math
import sys
import traceback
import uuid
from typing import Any, Sequence
from xml.etree.ElementTree import Element, SubElement, tostring

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status
from pythonfmu.enums import Fmi2Initial
from pythonfmu.variables import Boolean, Real, String

from .units import UNITS

GUID_NAMESPACE = uuid.UUID("6f1c1d2e-3b7a-5c4d-9e8f-0a1b2c3d4e5f")
TIME_EPS = 1e-9  # relative tolerance on communication points (s / s)
#: ... and at most this share of the step (a point 5e-10 s off is no step of 1e-12 s), but never
#: less than a few rounding units of the time itself
STEP_SHARE = 1e-6


class StepError(RuntimeError):
    """A doStep request or input that the FMU refuses; the message names the variable."""


class ModelState(enum.Enum):
    """Life-cycle states of an FMI 2.0 co-simulation slave (standard, section 4.2.4)."""

    INSTANTIATED = "instantiated"
    INITIALIZATION_MODE = "initializationMode"
    STEP_COMPLETE = "stepComplete"
    STEP_FAILED = "stepFailed"
    TERMINATED = "terminated"
    ERROR = "error"


_S = ModelState
_AFTER_INIT = {_S.STEP_COMPLETE, _S.STEP_FAILED, _S.TERMINATED, _S.ERROR}
#: FMI 2.0 CS state machine: the states in which each call that reaches the slave is allowed.
#: (Instantiate, FreeInstance and Reset are handled by pythonfmu's C++ layer.)
ALLOWED: dict[str, set[ModelState]] = {
    "fmi2SetupExperiment": {_S.INSTANTIATED},
    "fmi2EnterInitializationMode": {_S.INSTANTIATED},
    "fmi2ExitInitializationMode": {_S.INITIALIZATION_MODE},
    "fmi2DoStep": {_S.STEP_COMPLETE},
    "fmi2Terminate": {_S.STEP_COMPLETE, _S.STEP_FAILED},
    "fmi2Get": {_S.INITIALIZATION_MODE} | _AFTER_INIT,
    "fmi2Set": {_S.INSTANTIATED, _S.INITIALIZATION_MODE, _S.STEP_COMPLETE},
    "fmi2GetFMUstate": {_S.INSTANTIATED, _S.INITIALIZATION_MODE} | _AFTER_INIT,
    "fmi2SetFMUstate": {_S.INSTANTIATED, _S.INITIALIZATION_MODE} | _AFTER_INIT,
}


#: The log categories every block declares: pythonfmu's, one per status, and logAll.
LOG_CATEGORIES = dict(Fmi2Slave.log_categories)


class ArraySlave(Fmi2Slave):
    """A pythonfmu slave whose Real variables live in one numpy array. Subclasses set
    ``feedthrough`` and implement ``declare``, ``configure``, ``compute_outputs``, ``advance``."""

    log_categories = LOG_CATEGORIES

    #: True if outputs depend on inputs of the same instant (direct feedthrough).
    feedthrough = False
    author = "space-robot-fmi project"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._start: list[float] = []
        self._units: dict[int, str] = {}
        self._slots: dict[int, int] = {}  # value reference -> slot in self.values
        self._groups: dict[str, slice] = {}
        self._input_slots: list[int] = []
        self._derived_slots: list[int] = []
        self._discrete: dict[str, Any] = {}  # String and Boolean values by name
        self.time = 0.0
        self._clock = [0.0, 0.0, 0]  # base time, step size, steps since base
        self.stop_time: float | None = None
        self.state = ModelState.INSTANTIATED
        self._describing = False
        self._bad_outputs: str | None = None
        #: output group -> input groups it depends on (default: all inputs if feedthrough)
        self.output_dependencies: dict[str, tuple[str, ...]] = {}
        self.declare()
        self.values = np.array(self._start, dtype=float)
        self._slot_of = np.full(len(self.vars), -1, dtype=np.intp)
        self._is_parameter = np.zeros(len(self.values), dtype=bool)
        for vr, slot in self._slots.items():
            self._slot_of[vr] = slot
            self._is_parameter[slot] = self.vars[vr].causality == Fmi2Causality.parameter
        self._slot_cache: dict[tuple, tuple] = {}
        self._inputs = _block(self.values, self._input_slots)
        self._outputs = _block(self.values, [
            self._slots[vr] for vr, v in self.vars.items()
            if v.causality == Fmi2Causality.output and self._slots[vr] not in self._derived_slots])
        self._settable = np.zeros(len(self.values), dtype=bool)
        for vr, slot in self._slots.items():
            self._settable[slot] = self.vars[vr].causality in (Fmi2Causality.input,
                                                                Fmi2Causality.parameter)
        self._is_derived = np.zeros(len(self.values), dtype=bool)
        self._is_derived[self._derived_slots] = True
        self._derived_stale = True
        self._views = {g: self.values[sl] for g, sl in self._groups.items()}
        self._dirty = True

    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: str | None = None,
            debug=None):
        """Log ``msg`` with ``status``, in ``category`` (default: the status's own,
        ``logStatusWarning``...); a category this FMU does not declare is a programming error
        (ValueError), not a message no host can select."""
        if category is not None and category not in self.log_categories:
            raise ValueError(f"log category {category!r} is not declared by {self.modelName} "
                             f"({', '.join(self.log_categories)})")
        super().log(msg, status, category)

    # -- declaration -----------------------------------------------------------------------
    def declare(self) -> None:
        """Register the variables (subclass)."""
        raise NotImplementedError

    def add_real(self, name: str, causality: Fmi2Causality, unit: str, description: str,
                 start: float = 0.0, derived: bool = False) -> int:
        """Register one Real; return its slot in ``self.values``. A ``derived`` output is
        computed by ``compute_derived`` only when a host reads it."""
        if unit and unit not in UNITS:
            raise KeyError(f"unit {unit!r} of {name} is not in UNITS")
        slot = len(self._start)
        self._start.append(float(start))
        kwargs = _causality_kwargs(causality)
        var = Real(name, causality=causality, description=description,
                   getter=lambda: float(self.values[slot]),
                   setter=lambda v: self.values.__setitem__(slot, v), **kwargs)
        self.register_variable(var, nested=False)
        self._slots[var.value_reference] = slot
        self._units[var.value_reference] = unit
        if causality == Fmi2Causality.input:
            self._input_slots.append(slot)
        if derived:
            self._derived_slots.append(slot)
        return slot

    def add_group(self, group: str, names: Sequence[str], causality: Fmi2Causality,
                  units: Sequence[str], descriptions: Sequence[str], start=None,
                  derived: bool = False) -> None:
        """Register Reals ``group.<name>`` in consecutive slots; ``self.group(group)`` views them."""
        start = np.zeros(len(names)) if start is None else np.broadcast_to(start, (len(names),))
        first = len(self._start)
        for n, u, d, s in zip(names, units, descriptions, start):
            self.add_real(f"{group}.{n}", causality, u, d, s, derived)
        self._groups[group] = slice(first, len(self._start))

    def add_discrete(self, name: str, kind: type, description: str, start) -> None:
        """Register a String or Boolean parameter, read back with ``self.discrete(name)``."""
        self._discrete[name] = start
        cls = String if kind is str else Boolean
        var = cls(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                  description=description, start=start,
                  getter=lambda: self._discrete[name],
                  setter=lambda v: self._discrete.__setitem__(name, kind(v)))
        self.register_variable(var, nested=False)

    def add_parameters(self, table) -> None:
        """Register parameters from a table of declarations (``name``, ``unit``,
        ``description``, start ``value``; e.g. ``spacerobot.parameters.Parameter``): floats as
        Real, str as String, bool as Boolean."""
        for p in table:
            if isinstance(p.value, (bool, str)):
                self.add_discrete(p.name, type(p.value), p.description, p.value)
            else:
                self.add_real(p.name, Fmi2Causality.parameter, p.unit, p.description, p.value)

    def add_vector(self, group: str, coordinates, causality: Fmi2Causality, unit_suffix: str,
                   text, derived: bool = False) -> None:
        """Register ``group.<c.name>`` for each coordinate ``c`` (``name``, ``unit``,
        ``meaning``), unit ``c.unit + unit_suffix``, description ``text(c.meaning)``."""
        self.add_group(group, [c.name for c in coordinates], causality,
                       [c.unit + unit_suffix for c in coordinates],
                       [text(c.meaning) for c in coordinates], derived=derived)

    def group(self, name: str) -> np.ndarray:
        """Writable numpy view of a declared group (``self.values`` is only ever changed in
        place, so the view stays valid)."""
        return self._views[name]

    def discrete(self, name: str):
        """Value of a String or Boolean parameter."""
        return self._discrete[name]

    def parameters(self) -> dict[str, Any]:
        """All parameters by name (Reals as float), for ``configure``."""
        out: dict[str, Any] = {}
        for vr, var in self.vars.items():
            if var.causality == Fmi2Causality.parameter:
                out[var.name] = (float(self.values[self._slots[vr]]) if vr in self._slots
                                 else self._discrete[var.name])
        return out

    # -- hooks ---------------------------------------------------------------------------
    def configure(self) -> None:
        """Build the core objects from ``self.parameters()``; raise ValueError if invalid."""

    def compute_outputs(self) -> None:
        """Write the outputs at ``self.time`` from the state and (if feedthrough) the inputs."""

    def compute_derived(self) -> None:
        """Write the ``derived`` outputs (diagnostics) from the state (subclass, optional)."""

    def advance(self, t: float, h: float) -> None:
        """Advance the internal state from t to t + h; commit only if nothing raises."""

    def internal_state(self) -> dict:
        """JSON-able internal state beyond the variables (integrator state, integrals)."""
        return {}

    def restore_internal_state(self, state: dict) -> None:
        """Inverse of ``internal_state``."""

    # -- FMI life cycle ------------------------------------------------------------------
    @property
    def initialized(self) -> bool:
        """True once Initialization Mode was left successfully."""
        return self.state in _AFTER_INIT

    def _allowed(self, call: str) -> bool:
        """True if ``call`` is allowed in the current state; else log an error naming both."""
        if self.state in ALLOWED[call]:
            return True
        self.log(f"{self.instance_name}: {call} is not allowed in state {self.state.value} "
                 f"(FMI 2.0 allows it in: {', '.join(sorted(x.value for x in ALLOWED[call]))})",
                 Fmi2Status.error)
        return False

    def _require(self, call: str) -> None:
        """Like ``_allowed``, but raise (pythonfmu reports the call as failed)."""
        if not self._describing and not self._allowed(call):
            raise RuntimeError(f"{call} is not allowed in state {self.state.value}")

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._require("fmi2SetupExperiment")
        if not math.isfinite(start_time) or (stop_time is not None and not
                                             (math.isfinite(stop_time) and stop_time >= start_time)):
            self._refuse(f"fmi2SetupExperiment: startTime = {start_time!r}, stopTime = "
                         f"{stop_time!r}: need finite times with stopTime >= startTime")
        self.time = float(start_time)
        self.stop_time = None if stop_time is None else float(stop_time)

    def enter_initialization_mode(self):
        self._require("fmi2EnterInitializationMode")
        self.state = ModelState.INITIALIZATION_MODE

    def _initial_outputs(self) -> None:
        """Outputs in Initialization Mode, from the parameters (and inputs) set so far, as
        InitialUnknowns promises. Parameters may still be incomplete: then the start values
        stay and a warning says why (the real check comes at exitInitializationMode)."""
        self._derived_stale = True
        try:
            self.configure()
            self.compute_outputs()
        except Exception as exc:
            self.log(f"{self.instance_name}: outputs not computable yet in Initialization "
                     f"Mode: {exc}", Fmi2Status.warning)

    def exit_initialization_mode(self):
        self._require("fmi2ExitInitializationMode")
        try:
            self.configure()
            self.compute_outputs()
        except Exception as exc:
            self.log(f"{self.instance_name}: invalid parameter: {exc}", Fmi2Status.error)
            self.state = ModelState.ERROR
            raise
        self.state = ModelState.STEP_COMPLETE
        self._dirty = False
        self._derived_stale = True

    def terminate(self):
        # A refused terminate is only logged: hosts call it on the way out after any failure,
        # and an exception here would reach pythonfmu's teardown path (fmi2Fatal).
        if self._allowed("fmi2Terminate"):
            self.state = ModelState.TERMINATED

    def do_step(self, current_time: float, step_size: float) -> bool:
        if not self._allowed("fmi2DoStep"):
            return False
        try:
            self._check_step(current_time, step_size)  # a refused request changes nothing
        except StepError as exc:
            self.log(f"{self.instance_name}: doStep at t = {current_time!r}: {exc}",
                     Fmi2Status.error)
            return False
        try:
            self._check_inputs()
            self.advance(current_time, step_size)
            self.time = self._next_time(current_time, step_size)
            self._derived_stale = True
            if self.feedthrough:  # outputs wait for the inputs of the new instant
                self._dirty = True
            else:
                self.compute_outputs()
                self._check_outputs()
            return True
        except StepError as exc:
            self.log(f"{self.instance_name}: doStep at t = {current_time!r}: {exc}",
                     Fmi2Status.error)
        except Exception as exc:  # never let an exception reach the host as fmi2Fatal
            self.log(f"{self.instance_name}: doStep at t = {current_time!r} failed: "
                     f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}", Fmi2Status.error)
        # the state is as before the step (transactional), but FMI 2.0 allows only get,
        # terminate, reset or fmi2SetFMUstate after a discarded step
        self.state = ModelState.STEP_FAILED
        return False

    def _next_time(self, t: float, h: float) -> float:
        """t + h, computed as base + n h while the step size stays the same (no drift)."""
        if h != self._clock[1] or t != self._clock[0] + self._clock[2] * h:
            self._clock = [t, h, 0]
        self._clock[2] += 1
        return self._clock[0] + self._clock[2] * h

    def _check_step(self, t: float, h: float) -> None:
        if self._bad_outputs:
            raise StepError(self._bad_outputs)
        if not (math.isfinite(h) and h > 0):
            raise StepError(f"communicationStepSize = {h!r}: must be a finite number > 0 s")
        tol = TIME_EPS * max(1.0, abs(self.time))
        point_tol = max(4 * sys.float_info.epsilon * abs(self.time), min(tol, STEP_SHARE * h))
        if not abs(t - self.time) <= point_tol:
            raise StepError(f"currentCommunicationPoint = {t!r} s, expected {self.time!r} s "
                            "(the end of the previous step)")
        if self.stop_time is not None and t + h > self.stop_time + tol:
            raise StepError(f"step to {t + h!r} s passes the stop time {self.stop_time!r} s")

    def _check_inputs(self) -> None:
        self._check_finite(self._inputs, "input ")

    def _check_outputs(self) -> None:
        self._check_finite(self._outputs, "")

    def _check_finite(self, block: tuple, what: str) -> None:
        values, slots = block[0] if block[0] is not None else self.values[block[1]], block[1]
        if not len(slots) or math.isfinite(values.sum()):  # NaN and inf propagate into the sum
            return
        bad = ~np.isfinite(values)
        if bad.any():
            slot = int(slots[np.flatnonzero(bad)[0]])
            raise StepError(f"{what}{self._name_of_slot(slot)} = {float(self.values[slot])!r} "
                            "is not finite")

    def _name_of_slot(self, slot: int) -> str:
        vr = next(vr for vr, s in self._slots.items() if s == slot)
        return self.vars[vr].name

    # -- batched access --------------------------------------------------------------------
    def _slots_of(self, vrs) -> tuple[np.ndarray, bool, bool]:
        """Slots of Real value references, validated once per distinct list and cached;
        the flags say whether any of them is a parameter, or a derived output."""
        key = tuple(vrs)
        hit = self._slot_cache.get(key)
        if hit is None:
            bad = [vr for vr in key if not 0 <= vr < len(self._slot_of) or self._slot_of[vr] < 0]
            if bad:
                self._refuse(f"value reference {bad[0]} is not a Real variable of "
                             f"{self.modelName}")
            slots = self._slot_of[list(key)]
            hit = (slots, bool(self._is_parameter[slots].any()),
                   bool(self._is_derived[slots].any()))
            self._slot_cache[key] = hit
        return hit

    def _refuse(self, message: str):
        """Log an fmi2Error message and raise (pythonfmu then returns fmi2Fatal)."""
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)
        raise ValueError(message)

    def get_real(self, vrs):
        self._require("fmi2Get")
        if self.state == ModelState.INITIALIZATION_MODE:
            self._initial_outputs()
        elif self._dirty and self.feedthrough and self.initialized:
            self._dirty = False
            try:
                self.compute_outputs()
                self._check_outputs()
                self._bad_outputs = None
            except Exception as exc:  # outputs stay as computed; doStep refuses until fixed
                self._bad_outputs = f"outputs at t = {self.time!r} are invalid: {exc}"
                self.log(f"{self.instance_name}: {self._bad_outputs}", Fmi2Status.error)
        slots, _, derived = self._slots_of(vrs)
        if derived and self._derived_stale:
            try:
                self.compute_derived()
                self._derived_stale = False
            except Exception as exc:
                self.log(f"{self.instance_name}: diagnostics at t = {self.time!r} are invalid: "
                         f"{exc}", Fmi2Status.error)
        values = self.values[slots]
        if derived and not math.isfinite(values.sum()):  # never a silent NaN
            slot = int(slots[np.flatnonzero(~np.isfinite(values))[0]])
            self._refuse(f"{self._name_of_slot(slot)} = {float(self.values[slot])!r} at "
                         f"t = {self.time!r} is not finite")
        return values.tolist()

    def set_real(self, vrs, values):
        self._require("fmi2Set")
        slots, has_parameters, _ = self._slots_of(vrs)
        settable = self._settable[slots]
        if not settable.all():
            self._refuse_set([vr for vr, ok in zip(vrs, settable) if not ok])
        if has_parameters and self.initialized:
            self._refuse_set([vr for vr, s in zip(vrs, slots) if self._is_parameter[s]])
        self.values[slots] = values
        self._dirty = True
        self._bad_outputs = None

    def _refuse_set(self, vrs) -> None:
        """Refuse to set outputs, or fixed parameters after initialization (FMI 2.0 allows
        neither); nothing of the call is applied."""
        names = ", ".join(self.vars[vr].name for vr in vrs)
        if all(self.vars[vr].causality == Fmi2Causality.parameter for vr in vrs):
            self._refuse(f"{names}: fixed parameters cannot change after initialization")
        self._refuse(f"{names}: outputs cannot be set (only inputs and parameters)")

    def set_string(self, vrs, values):
        self._require("fmi2Set")
        if self.initialized:
            self._refuse_set(vrs)
        super().set_string(vrs, values)

    def set_boolean(self, vrs, values):
        self._require("fmi2Set")
        if self.initialized:
            self._refuse_set(vrs)
        super().set_boolean(vrs, values)

    def get_string(self, vrs):
        self._require("fmi2Get")
        return super().get_string(vrs)

    def get_boolean(self, vrs):
        self._require("fmi2Get")
        return super().get_boolean(vrs)

    # -- FMU state -------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict:
        self._require("fmi2GetFMUstate")
        return {"model": self.modelName, "values": self.values.tolist(),
                "discrete": dict(self._discrete), "time": self.time, "clock": list(self._clock),
                "stop_time": self.stop_time, "state": self.state.value, "dirty": self._dirty,
                "internal": self.internal_state()}

    def _set_fmu_state(self, state: dict):
        self._require("fmi2SetFMUstate")
        if not isinstance(state, dict) or state.get("model") != self.modelName:
            self._refuse(f"fmi2SetFMUstate: not a state of {self.modelName} "
                         f"(it is of {state.get('model') if isinstance(state, dict) else state!r})")
        before = self._get_fmu_state()
        try:
            self._restore(state)
        except Exception as exc:
            self._restore(before)
            self._refuse(f"fmi2SetFMUstate: not a state of this FMU ({type(exc).__name__}: {exc})")

    def _restore(self, state: dict) -> None:
        if len(state["values"]) != len(self.values):
            raise ValueError(f"{len(state['values'])} values, this FMU has {len(self.values)}")
        self.values[:] = state["values"]
        self._discrete.update(state["discrete"])
        self.time, self.stop_time = state["time"], state["stop_time"]
        self._clock = list(state["clock"])
        self.state = ModelState(state["state"])
        self._dirty = state["dirty"]
        if self.initialized:
            self.configure()
        self.restore_internal_state(state["internal"])
        self._derived_stale = True

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps(state).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict:
        try:
            out = json.loads(bytes(state).decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"fmi2DeSerializeFMUstate: {len(state)} bytes are not a serialized "
                             f"state of this FMU ({exc.__class__.__name__} at byte "
                             f"{getattr(exc, 'pos', getattr(exc, 'start', '?'))})") from None
        if not isinstance(out, dict) or "values" not in out:
            raise ValueError("fmi2DeSerializeFMUstate: the bytes are not a serialized FMU state")
        return out

    # -- model description -----------------------------------------------------------------
    def to_xml(self, model_options=dict()) -> Element:
        self._describing = True  # pythonfmu reads the start values through get_real
        try:
            root = super().to_xml(model_options)
        finally:
            self._describing = False
        root.attrib.pop("generationDateAndTime", None)
        variables = root.find("ModelVariables")
        for vr, element in enumerate(variables):
            unit = self._units.get(vr)
            if unit:
                element.find("Real").set("unit", unit)
            real = element.find("Real")
            if real is not None and real.get("start") is not None:
                # pythonfmu writes f"{start:.16g}", which is another double when the value
                # needs 17 digits (10 deg in rad); repr is the shortest text that reads back
                real.set("start", repr(float(self.vars[vr].start)))
        _insert_unit_definitions(root, sorted(set(u for u in self._units.values() if u)))
        self._write_model_structure(root)
        root.set("guid", "{00000000-0000-0000-0000-000000000000}")
        digest = hashlib.sha256(tostring(root)).hexdigest()
        root.set("guid", "{%s}" % uuid.uuid5(GUID_NAMESPACE, digest))
        return root

    def _write_model_structure(self, root: Element) -> None:
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        index = {vr: i + 1 for i, vr in enumerate(self.vars)}
        by_causality = {c: [vr for vr, v in self.vars.items() if v.causality == c]
                        for c in Fmi2Causality}
        outputs = by_causality[Fmi2Causality.output]
        inputs = by_causality[Fmi2Causality.input]
        parameters = by_causality[Fmi2Causality.parameter]
        if not outputs:
            return
        for tag, with_parameters in (("Outputs", False), ("InitialUnknowns", True)):
            node = SubElement(structure, tag)
            for vr in outputs:
                deps = (parameters if with_parameters else []) + self._input_dependencies(vr,
                                                                                          inputs)
                SubElement(node, "Unknown", {
                    "index": str(index[vr]),
                    "dependencies": " ".join(str(index[d]) for d in deps)})

    def _group_of(self, vr: int) -> str | None:
        slot = self._slots.get(vr)
        return next((g for g, sl in self._groups.items() if sl.start <= slot < sl.stop), None)

    def _input_dependencies(self, output_vr: int, inputs: list[int]) -> list[int]:
        """Inputs an output depends on at the same instant (``output_dependencies``)."""
        if not self.feedthrough:
            return []
        groups = self.output_dependencies.get(self._group_of(output_vr))
        return inputs if groups is None else [vr for vr in inputs if self._group_of(vr) in groups]


def _block(values: np.ndarray, slots: list[int]) -> tuple[np.ndarray | None, np.ndarray]:
    """(view or None, slot indices): a view when the slots are consecutive (the usual case),
    which spares a copy at every check."""
    slots = np.array(slots, dtype=np.intp)
    consecutive = len(slots) and np.array_equal(slots, np.arange(slots[0], slots[0] + len(slots)))
    return (values[slots[0]:slots[0] + len(slots)] if consecutive else None), slots


def _causality_kwargs(causality: Fmi2Causality) -> dict:
    if causality == Fmi2Causality.parameter:
        return {"variability": Fmi2Variability.fixed, "initial": Fmi2Initial.exact}
    if causality == Fmi2Causality.input:
        return {"variability": Fmi2Variability.continuous}
    return {"variability": Fmi2Variability.continuous, "initial": Fmi2Initial.calculated}


def _insert_unit_definitions(root: Element, units: list[str]) -> None:
    node = Element("UnitDefinitions")
    for unit in units:
        SubElement(SubElement(node, "Unit", {"name": unit}), "BaseUnit",
                   {k: str(v) for k, v in UNITS[unit].items()})
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, node)
