"""One FMU instance as the master sees it: fmpy underneath, batched numpy get/set on top.

Every FMI call goes through ``FmuInstance._check``: a status worse than fmi2Warning raises
``FmiError`` naming the component, the function, the simulation time and the FMU's last log
messages. After fmi2Fatal nothing else is called on the instance (the standard forbids it).
"""
from __future__ import annotations

import collections
import ctypes
import shutil
import tempfile
from ctypes import POINTER, byref, c_double
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2ValueReference)

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FATAL = 4

# fmpy's native logger proxy (which formats printf-style messages) keeps ONE Python logger for
# the whole process, the last one registered. So every instance registers the same dispatcher
# and tells itself apart by its componentEnvironment, an id into this table.
_LOGS: dict[int, collections.deque] = {}


def _dispatch(env, instance, status, category, message):
    text = message.decode("utf-8", "replace") if message else ""
    log = _LOGS.get(env or 0)
    if log is not None:
        log.append(f"[{STATUS[status] if 0 <= status < 6 else status}] {text}")


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


class FmiError(RuntimeError):
    """An FMI call returned a status worse than fmi2Warning."""

    def __init__(self, component: str, function: str, status: int, time: float | None,
                 messages: list[str]):
        super().__init__(component, function, status, time)
        self.component, self.function, self.status = component, function, status
        self.time, self.messages = time, messages

    def __str__(self) -> str:
        when = "" if self.time is None else f" at t = {self.time:.9g} s"
        log = ("".join(f"\n    {m}" for m in self.messages[-5:])
               or "\n    (the FMU logged nothing)")
        status = STATUS[self.status] if 0 <= self.status < 6 else self.status
        return f"{self.component}: {self.function}{when} returned fmi2{status}; FMU log:{log}"


class FmuInstance:
    """A co-simulation FMU loaded with fmpy and instantiated with logging on."""

    def __init__(self, name: str, path: Path | str, log_size: int = 50):
        self.name = name
        self.path = Path(path)
        self.model = read_model_description(str(path), validate=False)
        self.variables = {v.name: v for v in self.model.modelVariables}
        self.log = collections.deque(maxlen=log_size)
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
        folder = extract(str(self.path), unzipdir=str(unzip_dir))
        cs = self.model.coSimulation
        self.slave = FMU2Slave(guid=self.model.guid, unzipDirectory=folder,
                               modelIdentifier=cs.modelIdentifier, instanceName=self.name)
        self._fn = self.slave._functions
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = _LOGGER
        self._callbacks.componentEnvironment = id(self)
        _LOGS[id(self)] = self.log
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
            raise FmiError(self.name, "fmi2Instantiate", FATAL, None, list(self.log)) from exc
        self.component = self.slave.component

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
        """Set parameters/inputs by name, each with the setter of its declared type."""
        for name, value in values.items():
            kind = self.variables[name].type
            vr = self.value_references([name])
            if kind == "Real":
                self.call("fmi2SetReal", vr, 1, (c_double * 1)(float(value)))
            elif kind in ("Integer", "Enumeration"):
                self.call("fmi2SetInteger", vr, 1, (ctypes.c_int * 1)(int(value)))
            elif kind == "Boolean":
                self.call("fmi2SetBoolean", vr, 1, (ctypes.c_int * 1)(int(bool(value))))
            else:
                self.call("fmi2SetString", vr, 1, (ctypes.c_char_p * 1)(str(value).encode()))

    def real_transfer(self, function: str, names, buffer: np.ndarray):
        """A no-argument function calling fmi2GetReal or fmi2SetReal for ``names`` with the
        contiguous float64 ``buffer`` (which must outlive it). Value references, the C pointer
        and the call are prepared once: this runs several times per communication step."""
        if not (buffer.flags.c_contiguous and buffer.dtype == np.float64):
            raise TypeError("buffer must be a contiguous float64 array")
        c_function, component = self._fn[function], self.component
        vrs, n = self.value_references(names), len(names)
        pointer = buffer.ctypes.data_as(POINTER(c_double))
        check = self._check

        def transfer():
            status = c_function(component, vrs, n, pointer)
            if status > 1:
                check(function, status)
        return transfer

    def stepper(self):
        """A function ``step(t, h)`` calling fmi2DoStep, bound once (the per-step hot path)."""
        c_function, component = self._fn["fmi2DoStep"], self.component

        def step(t: float, h: float) -> None:
            status = c_function(component, t, h, 1)
            if status > 1:
                self.time = t
                self._check("fmi2DoStep", status)
        return step

    def close(self) -> None:
        """Terminate and free the instance (skipped after fmi2Fatal, as the standard says) and
        remove its extraction folder."""
        try:
            if self.slave is not None and not self.fatal:
                try:
                    self._fn["fmi2Terminate"](self.component)
                finally:
                    self.slave.freeInstance()
            self.slave = None
        finally:
            _LOGS.pop(id(self), None)
            if self._scratch is not None:
                shutil.rmtree(self._scratch, ignore_errors=True)
                self._scratch = None
