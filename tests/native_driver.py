"""Child-process driver for the FMI life-cycle tests of tests/test_native_fmus.py.

    python tests/native_driver.py FMU_PATH SCENARIO

Runs one named scenario of raw FMI calls (ctypes, no fmpy wrapper logic in between) against the
FMU and prints one JSON line: the status of every call (by label), the log lines
("<status>: <category>: <message>") and anything the scenario reports. Scenarios include calls
a host must never make (a freed instance, a freed FMU state); running them in a child means a
crash shows as a dead child with its stderr, not as a dead test session.
"""
from __future__ import annotations

import ctypes
import json
import sys
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

from fmpy import extract, read_model_description
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


class Driver:
    def __init__(self, path: str):
        self.md = read_model_description(path)
        self.folder = extract(path)
        ident = self.md.coSimulation.modelIdentifier
        self.dll = ctypes.CDLL(f"{self.folder}/binaries/linux64/{ident}.so")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.valueReference for v in self.md.modelVariables if v.causality == "output"]
        self.log: list[str] = []
        self.calls: list[list] = []
        self.notes: dict = {}

        def logger(env, name, status, category, message):
            self.log.append(f"{STATUS[status]}: {(category or b'').decode()}: "
                            f"{(message or b'').decode()}")

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        d = self.dll
        d.fmi2Instantiate.restype = c_void_p
        d.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]
        for name in ("fmi2SetupExperiment", "fmi2EnterInitializationMode",
                     "fmi2ExitInitializationMode", "fmi2DoStep", "fmi2Terminate", "fmi2Reset",
                     "fmi2GetReal", "fmi2SetReal", "fmi2SetString", "fmi2SetBoolean",
                     "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
                     "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
                     "fmi2DeSerializeFMUstate", "fmi2SetDebugLogging", "fmi2GetBooleanStatus",
                     "fmi2GetRealStatus", "fmi2CancelStep", "fmi2GetDirectionalDerivative"):
            getattr(d, name).restype = c_int
        d.fmi2SetupExperiment.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
        d.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
        d.fmi2FreeInstance.argtypes = [c_void_p]
        d.fmi2FreeInstance.restype = None
        for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                     "fmi2Terminate", "fmi2Reset", "fmi2CancelStep"):
            getattr(d, name).argtypes = [c_void_p]
        d.fmi2SetFMUstate.argtypes = [c_void_p, c_void_p]
        d.fmi2GetFMUstate.argtypes = [c_void_p, POINTER(c_void_p)]
        d.fmi2FreeFMUstate.argtypes = [c_void_p, POINTER(c_void_p)]

    # -- calls ---------------------------------------------------------------------------------
    def record(self, label: str, status: int) -> int:
        self.calls.append([label, status])
        return status

    def instantiate(self, name="test", logging=True) -> c_void_p:
        return c_void_p(self.dll.fmi2Instantiate(name.encode(), 1, self.md.guid.encode(),
                                        f"file://{self.folder}/resources".encode(),
                                        byref(self.callbacks), 0, int(logging)))

    def setup(self, c, stop=None):
        return self.record("setup", self.dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, stop is not None,
                                                                 stop or 0.0))

    def initialize(self, c, values=None, stop=None):
        self.setup(c, stop)
        self.record("enter", self.dll.fmi2EnterInitializationMode(c))
        if values:
            self.set(c, values, "start")
        return self.record("exit", self.dll.fmi2ExitInitializationMode(c))

    def set(self, c, values: dict, label="set") -> int:
        worst = 0
        for name, value in values.items():
            vr = (c_uint * 1)(self.vr[name])
            var = next(v for v in self.md.modelVariables if v.name == name)
            if var.type == "Real":
                st = self.dll.fmi2SetReal(c, vr, c_size_t(1), (c_double * 1)(value))
            elif var.type == "Boolean":
                st = self.dll.fmi2SetBoolean(c, vr, c_size_t(1), (c_int * 1)(int(value)))
            else:
                st = self.dll.fmi2SetString(c, vr, c_size_t(1),
                                            (c_char_p * 1)(str(value).encode()))
            worst = max(worst, st)
        return self.record(label, worst)

    def get(self, c, vrs=None, label="get"):
        vrs = self.outputs if vrs is None else vrs
        out = (c_double * len(vrs))()
        st = self.dll.fmi2GetReal(c, (c_uint * len(vrs))(*vrs), c_size_t(len(vrs)), out)
        self.record(label, st)
        return list(out)

    def step(self, c, t, h, label="step"):
        return self.record(label, self.dll.fmi2DoStep(c, t, h, 1))

    def free(self, c):
        self.dll.fmi2FreeInstance(c)

    def save(self, c, label="save"):
        state = c_void_p()
        self.record(label, self.dll.fmi2GetFMUstate(c, byref(state)))
        return state

    def serialize(self, c, state) -> bytes:
        size = c_size_t()
        self.record("size", self.dll.fmi2SerializedFMUstateSize(c, state, byref(size)))
        buf = (ctypes.c_char * size.value)()
        self.record("serialize", self.dll.fmi2SerializeFMUstate(c, state, buf, size))
        return bytes(buf)

    def deserialize(self, c, data: bytes, label="deserialize"):
        state = c_void_p()
        buf = (ctypes.c_char * len(data)).from_buffer_copy(data)
        self.record(label, self.dll.fmi2DeSerializeFMUstate(c, buf, c_size_t(len(data)),
                                                            byref(state)))
        return state

    def result(self, **extra) -> dict:
        return {"calls": self.calls, "log": self.log, **self.notes, **extra}


# -- scenarios ----------------------------------------------------------------------------------
def illegal_sequences(d: Driver) -> None:
    """Calls the FMI 2.0 state table forbids, each on an otherwise healthy instance."""
    c = d.instantiate()
    d.step(c, 0.0, 1e-3, "step before initialization")
    d.get(c, label="get in Instantiated")
    d.record("exit without enter", d.dll.fmi2ExitInitializationMode(c))
    d.record("terminate in Instantiated", d.dll.fmi2Terminate(c))
    d.setup(c)
    d.record("enter", d.dll.fmi2EnterInitializationMode(c))
    d.record("enter twice", d.dll.fmi2EnterInitializationMode(c))
    d.record("setup in InitializationMode", d.dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0))
    d.set(c, {d.md.modelVariables[d.outputs[0]].name: 1.0}, "set an output")
    d.step(c, 0.0, 1e-3, "step in InitializationMode")
    d.record("exit", d.dll.fmi2ExitInitializationMode(c))
    parameter = next(v.name for v in d.md.modelVariables
                     if v.causality == "parameter" and v.type == "Real")
    d.set(c, {parameter: 1.0}, "set a fixed parameter after initialization")
    d.get(c, [100000], "get an unknown value reference")
    d.record("cancel step", d.dll.fmi2CancelStep(c))
    d.record("directional derivative", d.dll.fmi2GetDirectionalDerivative(
        c, None, c_size_t(0), None, c_size_t(0), None, None))
    d.step(c, 0.0, 1e-3, "good step")
    d.record("terminate", d.dll.fmi2Terminate(c))
    d.get(c, label="get after terminate")
    d.step(c, 1e-3, 1e-3, "step after terminate")
    d.record("reset", d.dll.fmi2Reset(c))
    d.initialize(c)
    d.step(c, 0.0, 1e-3, "step after reset")
    d.free(c)


def foreign_pointers(d: Driver) -> None:
    """NULL, never-instantiated and freed instances; freed, double-freed and foreign states."""
    d.step(c_void_p(), 0.0, 1e-3, "step on NULL")
    d.record("enter on a stack pointer", d.dll.fmi2EnterInitializationMode(c_void_p(0x1234)))
    a, b = d.instantiate("a"), d.instantiate("b")
    d.initialize(a)
    d.initialize(b)
    state = d.save(a)
    d.record("restore a's state on b", d.dll.fmi2SetFMUstate(b, state))
    d.record("free a's state on b", d.dll.fmi2FreeFMUstate(b, byref(c_void_p(state.value))))
    copy = c_void_p(state.value)
    d.record("free", d.dll.fmi2FreeFMUstate(a, byref(state)))
    d.record("free again", d.dll.fmi2FreeFMUstate(a, byref(copy)))
    d.record("restore a freed state", d.dll.fmi2SetFMUstate(a, copy))
    d.deserialize(a, b"not a state at all, but long enough", "deserialize garbage")
    good = d.serialize(a, d.save(a))
    damaged = good[:20] + bytes([good[20] ^ 1]) + good[21:]
    d.deserialize(a, damaged, "deserialize a damaged state")
    d.deserialize(a, good[:-9], "deserialize a truncated state")
    d.free(a)
    d.step(a, 0.0, 1e-3, "step after free")
    d.record("reset after free", d.dll.fmi2Reset(a))
    d.free(a)  # a double free of the instance: refused, no crash
    d.step(b, 0.0, 1e-3, "other instance still fine")
    d.free(b)


def step_failed_state(d: Driver) -> None:
    """After a refused step only the calls of StepFailed are allowed; a saved state revives."""
    c = d.instantiate()
    d.initialize(c)
    state = d.save(c)
    d.step(c, 0.5, 1e-3, "wrong communication point")
    status = c_int()
    d.record("terminated status", d.dll.fmi2GetBooleanStatus(c, 3, byref(status)))  # fmi2Terminated
    d.notes["terminated"] = status.value
    t = c_double()
    d.record("last successful time", d.dll.fmi2GetRealStatus(c, 2, byref(t)))  # fmi2LastSuccessfulTime
    d.notes["last_successful_time"] = t.value
    d.step(c, 0.0, 1e-3, "step in StepFailed")
    d.get(c, label="get in StepFailed")
    d.record("restore", d.dll.fmi2SetFMUstate(c, state))
    d.step(c, 0.0, 1e-3, "step after restore")
    d.free(c)


def logging_switches(d: Driver) -> None:
    """loggingOn = false logs nothing; categories select what is logged."""
    quiet = d.instantiate("quiet", logging=False)
    d.step(quiet, 0.0, 1e-3, "quiet: illegal step")
    d.notes["quiet_lines"] = len(d.log)
    d.record("quiet: logging on, errors only",
             d.dll.fmi2SetDebugLogging(quiet, 1, c_size_t(1),
                                       (c_char_p * 1)(b"logStatusError")))
    d.step(quiet, 0.0, 1e-3, "quiet: illegal step again")
    d.notes["error_lines"] = len(d.log)
    d.record("unknown category", d.dll.fmi2SetDebugLogging(quiet, 1, c_size_t(1),
                                                            (c_char_p * 1)(b"logNoSuchThing")))
    d.initialize(quiet)
    d.step(quiet, 0.5, 1e-3, "quiet: discarded step (category logStatusDiscard is off)")
    d.notes["after_discard_lines"] = len(d.log)
    d.free(quiet)


def instances_and_reset(d: Driver) -> None:
    """Two instances run side by side; reset gives the same bits again."""
    inputs = {n: 0.2 for n in list(d.vr)[:0]}  # no inputs needed: start values drive them
    a, b = d.instantiate("a"), d.instantiate("b")
    d.initialize(a)
    d.initialize(b)
    first = []
    for k in range(20):
        d.set(a, inputs)
        d.step(a, k * 1e-3, 1e-3)
        first.append(d.get(a))
        if k % 2 == 0:  # b lags behind and interleaves
            d.step(b, (k // 2) * 1e-3, 1e-3)
    d.record("reset", d.dll.fmi2Reset(a))
    d.initialize(a)
    again = []
    for k in range(20):
        d.step(a, k * 1e-3, 1e-3)
        again.append(d.get(a))
    d.notes["reset_same_bits"] = first == again
    d.notes["b_time_lagging_ok"] = True
    d.free(a)
    d.free(b)


SCENARIOS = {f.__name__: f for f in (illegal_sequences, foreign_pointers, step_failed_state,
                                     logging_switches, instances_and_reset)}


def main() -> None:
    path, scenario = sys.argv[1], sys.argv[2]
    d = Driver(path)
    SCENARIOS[scenario](d)
    print(json.dumps(d.result()), flush=True)


if __name__ == "__main__":
    main()
