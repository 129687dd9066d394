"""One FMU instance as the master sees it: fmpy underneath, batched typed get/set on top.

Every FMI call goes through ``FmuInstance._check``: a status worse than fmi2Warning raises
``FmiError`` naming the component, the function, the simulation time and the FMU's last log
messages. After fmi2Fatal nothing else is called on the instance (the standard forbids it).

Transfers are prepared once per run (value references, ctypes buffers and C pointers) and
called several times per communication step: ``getter``/``setter`` move numbers (Real,
Integer, Enumeration, Boolean) between the FMU and float64 numpy buffers, ``string_getter``/
``string_setter`` move String values through a Python list. Each prepared number transfer and
``stepper`` also carries ``compiled`` (``cosim.kernel.Compiled``): the same work for the
master's compiled loop.
"""
from __future__ import annotations

import collections
import ctypes
import shutil
import tempfile
from ctypes import byref, c_char_p, c_double, c_int, c_size_t, c_void_p
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2ValueReference)

from . import kernel
from .kernel import Compiled

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FATAL = 4
#: FMI type -> (numpy dtype of its C buffer, name part of fmi2Get*/fmi2Set*).
NUMERIC = {"Real": (np.float64, "Real"), "Integer": (np.int32, "Integer"),
           "Enumeration": (np.int32, "Integer"), "Boolean": (np.int32, "Boolean")}

# fmpy's native logger proxy (which formats printf-style messages) keeps ONE Python logger for
# the whole process, the last one registered. So every instance registers the same dispatcher
# and tells itself apart by its componentEnvironment, an id into this table.
_LOGS: dict[int, "FmuInstance"] = {}


def _dispatch(env, instance, status, category, message):
    fmu = _LOGS.get(env or 0)
    if fmu is not None:
        fmu.logged(status, category.decode("utf-8", "replace") if category else "",
                   message.decode("utf-8", "replace") if message else "")


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


class SimulationError(RuntimeError):
    """A run stopped before its stop time: ``component`` (or None for the master itself),
    ``function`` (the call or stage that failed), ``time`` (s, the communication point) and
    the FMU's last log ``messages``. ``reason`` names the kind for the status sidecar."""

    reason = "simulation"

    def __init__(self, component: str | None, function: str, time: float | None,
                 messages: list[str] | None = None, what: str = ""):
        super().__init__(component, function, time)
        self.component, self.function, self.time = component, function, time
        self.messages, self.what = list(messages or []), what
        self.notes: list[str] = []  # what else went wrong while stopping

    def headline(self) -> str:
        """The one-line description (no FMU log)."""
        when = "" if self.time is None else f" at t = {self.time:.9g} s"
        who = f"{self.component}: " if self.component else ""
        return f"{who}{self.describe(when)}" + "".join(f"; {n}" for n in self.notes)

    def describe(self, when: str) -> str:
        """What went wrong, with ``when`` (" at t = ... s" or "") where the time belongs."""
        return f"{self.function}{when}: {self.what}"

    def __str__(self) -> str:
        if self.component is None:
            return self.headline()
        log = ("".join(f"\n    {m}" for m in self.messages[-5:])
               or "\n    (the FMU logged nothing)")
        return f"{self.headline()}; FMU log:{log}"


class FmiError(SimulationError):
    """An FMI call returned a status worse than fmi2Warning."""

    reason = "fmu"

    def __init__(self, component: str, function: str, status: int, time: float | None,
                 messages: list[str]):
        super().__init__(component, function, time, messages)
        self.status = status

    def describe(self, when: str) -> str:
        status = STATUS[self.status] if 0 <= self.status < 6 else self.status
        return f"{self.function}{when} returned fmi2{status}"


class NonFiniteOutput(SimulationError):
    """An FMU returned NaN or infinity for a Real output (the master refuses to pass it on)."""

    reason = "non-finite output"

    def __init__(self, component: str, variable: str, value: float, messages: list[str]):
        super().__init__(component, "fmi2GetReal", None, messages)
        self.variable, self.value = variable, value

    def describe(self, when: str) -> str:
        return f"output {self.variable} = {self.value!r}{when} is not finite (fmi2GetReal)"


def unit_of(variable) -> str:
    """Declared unit of an fmpy model variable ('' if none), directly or through its type."""
    return variable.unit or getattr(variable.declaredType, "unit", "") or ""


class FmuInstance:
    """A co-simulation FMU loaded with fmpy and instantiated with logging on.

    Raises ValueError (one line naming the file) if ``path`` is not a readable FMI 2.0
    co-simulation FMU.
    """

    def __init__(self, name: str, path: Path | str, log_size: int = 50):
        self.name = name
        self.path = Path(path)
        try:
            self.model = read_model_description(str(path), validate=False)
        except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds for a bad file
            raise ValueError(f"{path}: not a readable FMU ({type(exc).__name__}: {exc})") \
                from None
        if self.model.fmiVersion != "2.0" or self.model.coSimulation is None:
            raise ValueError(f"{path}: FMI {self.model.fmiVersion} without co-simulation; "
                             "the master runs FMI 2.0 co-simulation FMUs")
        self.variables = {v.name: v for v in self.model.modelVariables}
        self.units = {u.name: u.baseUnit for u in self.model.unitDefinitions}
        self.log = collections.deque(maxlen=log_size)
        #: where every message also goes (``cosim.fmulog.RunLog``; set by the execution)
        self.journal = None
        #: fmi2SetDebugLogging categories after instantiation (None: leave every category on)
        self.debug_categories: list[str] | None = None
        self.time: float | None = None
        self.fatal = False
        self.slave: FMU2Slave | None = None
        self._scratch: Path | None = None

    # -- set-up ----------------------------------------------------------------------------
    def instantiate(self, unzip_dir: Path | None = None) -> None:
        """Extract (into ``unzip_dir``, or a temporary folder removed by ``close``), load and
        instantiate (loggingOn = true, messages kept in ``self.log``)."""
        if unzip_dir is None:
            unzip_dir = self._scratch = Path(tempfile.mkdtemp(prefix=f"fmu_{self.name}_"))
        try:
            folder = extract(str(self.path), unzipdir=str(unzip_dir))
        except Exception as exc:  # noqa: BLE001 - zipfile/OS errors of a damaged archive
            raise FmiError(self.name, "fmi2Instantiate", FATAL, None,
                           [f"cannot extract {self.path}: {type(exc).__name__}: {exc}"]) \
                from None
        cs = self.model.coSimulation
        self.slave = FMU2Slave(guid=self.model.guid, unzipDirectory=folder,
                               modelIdentifier=cs.modelIdentifier, instanceName=self.name)
        self._fn = self.slave._functions
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = _LOGGER
        self._callbacks.componentEnvironment = id(self)
        _LOGS[id(self)] = self
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(byref(self._callbacks))
        except (ImportError, OSError):  # pragma: no cover - fmpy without its native proxy
            pass
        try:
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            self.slave = None
            raise FmiError(self.name, "fmi2Instantiate", FATAL, None, list(self.log)) from exc
        self.component = self.slave.component
        if self.debug_categories is not None:
            names = [c.encode() for c in self.debug_categories]
            self.call("fmi2SetDebugLogging", 1 if names else 0, len(names),
                      (c_char_p * max(1, len(names)))(*names))

    def logged(self, status: int, category: str, text: str) -> None:
        """A message from the FMU's logger callback: kept in ``log`` (the last ``log_size``,
        for failure reports) and handed to ``journal``."""
        self.log.append(f"[{STATUS[status] if 0 <= status < 6 else status}] {text}")
        if self.journal is not None:
            self.journal.add(self.name, status, category, text)

    @property
    def log_categories(self) -> list[str]:
        """The LogCategories of the model description."""
        return [c.name for c in getattr(self.model, "logCategories", None) or []]

    def _check(self, function: str, status: int) -> None:
        if status > 1:
            self.fatal = self.fatal or status >= FATAL
            raise FmiError(self.name, function, status, self.time, list(self.log))

    def value_references(self, names) -> ctypes.Array:
        """A ctypes array of the value references of ``names`` (KeyError names the unknown)."""
        vrs = [self.variables[n].valueReference for n in names]
        return (fmi2ValueReference * len(vrs))(*vrs)

    # -- FMI calls ---------------------------------------------------------------------------
    def call(self, function: str, *args) -> None:
        """Call an fmi2 function on this instance (``component`` is passed for you)."""
        self._check(function, self._fn[function](self.component, *args))

    def setup(self, start: float, stop: float | None) -> None:
        """fmi2SetupExperiment then fmi2EnterInitializationMode."""
        self.time = start
        self.call("fmi2SetupExperiment", 0, 0.0, start, stop is not None,
                  0.0 if stop is None else stop)
        self.call("fmi2EnterInitializationMode")

    def set_start_values(self, values: dict) -> None:
        """Set parameters/inputs by name, each with the setter of its declared type (values
        already checked against the types by ``cosim.checks.check_against_models``;
        Enumeration values by item name or number)."""
        for name, value in values.items():
            var = self.variables[name]
            vr = self.value_references([name])
            if var.type == "Real":
                self.call("fmi2SetReal", vr, 1, (c_double * 1)(float(value)))
            elif var.type == "Enumeration":
                self.call("fmi2SetInteger", vr, 1, (c_int * 1)(enumeration_value(var, value)))
            elif var.type in ("Integer", "Boolean"):
                self.call(f"fmi2Set{var.type}", vr, 1, (c_int * 1)(int(value)))
            else:
                self.call("fmi2SetString", vr, 1, (c_char_p * 1)(str(value).encode()))

    def raw(self, function: str):
        """The fmi2 ``function`` of this FMU's library as a ctypes pointer *without* argtypes
        (restype fmi2Status): its arguments must be ctypes objects (the component as
        ``c_void_p``, sizes as ``c_size_t``, times as ``c_double``) and are passed as given.
        fmpy's own pointers convert every argument through their argtypes, which costs about
        1 us a call here; the prepared transfers below are called ten times per step."""
        dll = self.slave.dll
        function_pointer = dll._FuncPtr((function, dll))
        function_pointer.restype = c_int
        return function_pointer

    def _batched(self, function: str, names, array: np.ndarray):
        """A no-argument function calling ``function`` (an fmi2Get*/fmi2Set*) for ``names`` on
        the memory of the numpy ``array`` (which must outlive it); value references, the C
        arguments and the call are prepared once, as this runs several times per step."""
        c_function, check = self.raw(function), self._check
        component, vrs = c_void_p(self.component), self.value_references(names)
        n, pointer = c_size_t(len(names)), c_void_p(array.ctypes.data)

        def transfer(keep=array):  # ``keep``: the memory behind ``pointer`` stays alive
            status = c_function(component, vrs, n, pointer)
            if status > 1:
                check(function, status)
        at = kernel.address(c_function)
        transfer.compiled = None if at is None else Compiled(
            [kernel.op(kernel.CALL, len(names), pointer.value, function=at,
                       component=component.value, vr=ctypes.addressof(vrs))],
            lambda status, t: check(function, status), (array, vrs, c_function))
        return transfer

    def getter(self, kind: str, names, out: np.ndarray, check_finite: bool = True):
        """A no-argument function reading the ``kind`` variables ``names`` into the contiguous
        float64 view ``out`` (which must outlive it). Real outputs that come back non-finite
        raise NonFiniteOutput naming the first one (unless ``check_finite`` is false)."""
        dtype, part = NUMERIC[kind]
        _check_buffer(out)
        if kind == "Real":
            transfer = self._batched("fmi2GetReal", names, out)
            if not check_finite:
                return transfer
            # out . 0 is NaN if and only if some value is NaN or infinite: one BLAS call, no
            # temporary array (np.isfinite(out).all() costs three times as much)
            dot, zeros, names = out.dot, np.zeros(len(names)), list(names)

            def not_finite():
                i = int(np.flatnonzero(~np.isfinite(out))[0])
                raise NonFiniteOutput(self.name, names[i], float(out[i]), list(self.log))

            def get_real():
                transfer()
                check = dot(zeros)
                if check != check:
                    not_finite()

            def fail(status, t):
                not_finite() if status == kernel.NON_FINITE else transfer.compiled.fail(status, t)
            get_real.compiled = kernel.around(
                transfer.compiled, after=[kernel.op(kernel.FINITE, len(names), out.ctypes.data)],
                fail=fail, keep=(out,))
            return get_real
        scratch = np.zeros(len(names), dtype=dtype)
        transfer, copyto = self._batched(f"fmi2Get{part}", names, scratch), np.copyto

        def get_numbers():
            transfer()
            copyto(out, scratch)
        get_numbers.compiled = kernel.around(transfer.compiled, after=[
            kernel.op(kernel.TO_DOUBLE, len(names), out.ctypes.data, scratch.ctypes.data)],
            keep=(out, scratch))
        return get_numbers

    def setter(self, kind: str, names, values: np.ndarray):
        """A no-argument function writing the contiguous float64 ``values`` (which must outlive
        it) to the ``kind`` inputs ``names`` (Integer/Boolean: converted to C int)."""
        dtype, part = NUMERIC[kind]
        _check_buffer(values)
        if kind == "Real":
            return self._batched("fmi2SetReal", names, values)
        scratch = np.zeros(len(names), dtype=dtype)
        transfer, copyto = self._batched(f"fmi2Set{part}", names, scratch), np.copyto

        def set_numbers():
            copyto(scratch, values, casting="unsafe")
            transfer()
        set_numbers.compiled = kernel.around(transfer.compiled, before=[
            kernel.op(kernel.TO_INT, len(names), scratch.ctypes.data, values.ctypes.data)],
            keep=(values, scratch))
        return set_numbers

    def string_getter(self, names, store: list, index: list[int]):
        """A no-argument function reading the String variables ``names`` into
        ``store[index[i]]`` (as bytes, copied out of the FMU's memory)."""
        c_function, check = self.raw("fmi2GetString"), self._check
        component, vrs = c_void_p(self.component), self.value_references(names)
        n = len(names)
        buffer, size = (c_char_p * n)(), c_size_t(n)

        def get_strings():
            status = c_function(component, vrs, size, buffer)
            if status > 1:
                check("fmi2GetString", status)
            for i, k in enumerate(index):
                store[k] = buffer[i] or b""
        return get_strings

    def string_setter(self, names, store: list, index: list[int]):
        """A no-argument function writing ``store[index[i]]`` (bytes) to String inputs."""
        c_function, check = self.raw("fmi2SetString"), self._check
        component, vrs = c_void_p(self.component), self.value_references(names)
        n = len(names)
        size = c_size_t(n)

        def set_strings():
            buffer = (c_char_p * n)(*[store[k] for k in index])
            status = c_function(component, vrs, size, buffer)
            if status > 1:
                check("fmi2SetString", status)
        return set_strings

    def stepper(self):
        """A function ``step(t, h)`` calling fmi2DoStep, bound once (the per-step hot path)."""
        c_function, component, true = self.raw("fmi2DoStep"), c_void_p(self.component), 1

        def step(t: float, h: float) -> None:
            status = c_function(component, c_double(t), c_double(h), true)
            if status > 1:
                fail(status, t)

        def fail(status: int, t: float) -> None:
            self.time = t
            self._check("fmi2DoStep", status)
        at = kernel.address(c_function)
        step.compiled = None if at is None else Compiled(
            [kernel.op(kernel.STEP, function=at, component=component.value)], fail, (c_function,))
        return step

    def close(self) -> None:
        """Terminate and free the instance (skipped after fmi2Fatal, as the standard says) and
        remove its extraction folder."""
        try:
            if self.slave is not None and not self.fatal:
                try:
                    self._fn["fmi2Terminate"](self.component)
                finally:
                    self.slave.fmi2FreeInstance(self.component)
                    _release_pythonfmu_state(self.slave.dll)
                    self.slave.freeLibrary()
            self.slave = None
        finally:
            _LOGS.pop(id(self), None)
            if self._scratch is not None:
                shutil.rmtree(self._scratch, ignore_errors=True)
                self._scratch = None


def _release_pythonfmu_state(dll) -> None:
    """Work around a use-after-free at process exit in pythonfmu's binary (0.6 to at least
    0.7.0, PySlaveInstance.cpp): its global ``std::shared_ptr<PyState> pyState`` is destroyed by
    the C++ exit handlers, then its ``__attribute__((destructor))`` function runs
    ``finalizePythonInterpreter()``, which assigns to that destroyed object and frees its control
    block again. Depending on the heap layout, the process aborts at exit ("free(): corrupted
    unsorted chunks", "corrupted double-linked list"). Calling the exported
    ``finalizePythonInterpreter`` once the library's last instance is freed (each FmuInstance
    loads its own copy of the library) releases PyState while everything is alive, so the exit
    handlers find an empty pointer. Libraries without that symbol are left alone."""
    try:
        release = dll.finalizePythonInterpreter
    except AttributeError:
        return
    release.argtypes, release.restype = [], None
    release()


def enumeration_value(variable, value) -> int:
    """The integer of an Enumeration value given as an item name or a number (ValueError)."""
    if isinstance(value, str):
        items = {i.name: i.value for i in getattr(variable.declaredType, "items", None) or []}
        if value not in items:
            raise ValueError(f"{variable.name}: {value!r} is not an item of its enumeration "
                             f"({', '.join(items) or 'none'})")
        return int(items[value])
    return int(value)


def _check_buffer(buffer: np.ndarray) -> None:
    if not (buffer.flags.c_contiguous and buffer.dtype == np.float64):
        raise TypeError("buffer must be a contiguous float64 array")
