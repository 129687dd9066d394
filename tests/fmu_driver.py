"""Child-process driver for robustness tests: run FMI call scripts, report statuses and logs.

    python tests/fmu_driver.py FMU_PATH SCRIPTS_JSON

Each script is ``{"name", "start": {var: value}, "stop": float | null, "actions": [...]}`` with
actions ``["step", t, h]``, ``["set", {var: value}]``, ``["get"]`` (all outputs; records whether
they are finite), ``["values", [var, ...]]`` (records the values), ``["get_vr", vr]``,
``["save"]``, ``["restore"]``, ``["checkpoint"]`` (after an accepted step save the state, after a
refused one restore it: FMI 2.0 allows nothing else to go on after fmi2Discard). A fresh instance runs each
script; the driver prints one JSON line per script: the status of every call and the FMU's log.
Running in a child process means a crash of the host would show as a dead child, not a dead
test session. ``play`` runs a script on any object with the calls of ``FmpyApi``:
``slave_driver.SlaveApi`` runs the same scripts on the Python slave itself, in process.
"""
from __future__ import annotations

import ctypes
import json
import math
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

STATUS = ["ok", "warning", "discard", "error", "fatal"]


class FmpyApi:
    """The calls of a script on one fresh fmpy instance (statuses as the FMU returns them)."""

    def __init__(self, folder: str, md, log: list[str]):
        def logger(env, name, status, category, message):
            log.append(f"{STATUS[status]}: {message.decode()}")

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.variables = {v.name: v for v in md.modelVariables}
        self.outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        self._slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                                modelIdentifier=md.coSimulation.modelIdentifier,
                                instanceName="test")
        self._slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        self._fn, self._c = self._slave._functions, self._slave.component
        self._state = ctypes.c_void_p()

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def setup(self, stop) -> int:
        return self._fn["fmi2SetupExperiment"](self._c, 0, 0.0, 0.0, stop is not None,
                                               stop or 0.0)

    def enter(self) -> int:
        return self._fn["fmi2EnterInitializationMode"](self._c)

    def exit(self) -> int:
        return self._fn["fmi2ExitInitializationMode"](self._c)

    def set(self, values: dict) -> int:
        fn, c, worst = self._fn, self._c, 0
        for name, value in values.items():
            var = self.variables[name]
            vr = (ctypes.c_uint * 1)(var.valueReference)
            if var.type == "Real":
                st = fn["fmi2SetReal"](c, vr, 1, (ctypes.c_double * 1)(value))
            elif var.type == "Boolean":
                st = fn["fmi2SetBoolean"](c, vr, 1, (ctypes.c_int * 1)(int(value)))
            else:
                st = fn["fmi2SetString"](c, vr, 1, (ctypes.c_char_p * 1)(str(value).encode()))
            worst = max(worst, st)
        return worst

    def get(self, vrs) -> tuple[int, list[float]]:
        out = (ctypes.c_double * len(vrs))()
        st = self._fn["fmi2GetReal"](self._c, (ctypes.c_uint * len(vrs))(*vrs), len(vrs), out)
        return st, list(out)

    def step(self, t: float, h: float) -> int:
        return self._fn["fmi2DoStep"](self._c, t, h, 1)

    def save(self) -> int:
        return self._fn["fmi2GetFMUstate"](self._c, ctypes.byref(self._state))

    def restore(self) -> int:
        return self._fn["fmi2SetFMUstate"](self._c, self._state)

    def close(self) -> None:
        self._fn["fmi2Terminate"](self._c)
        self._slave.freeInstance()


def play(api, script: dict) -> list[list]:
    """Run one script's calls on ``api`` (``FmpyApi`` or ``slave_driver.SlaveApi``): the
    status of every call, as ``[kind, status, ...]``."""
    calls: list[list] = []
    calls.append(["setup", api.setup(script.get("stop"))])
    calls.append(["enter", api.enter()])
    calls.append(["start", api.set(script.get("start", {}))])
    calls.append(["exit", api.exit()])
    for action in script.get("actions", []) if calls[-1][1] < 3 else []:
        kind = action[0]
        if kind == "step":
            calls.append(["step", api.step(action[1], action[2])])
        elif kind == "set":
            calls.append(["set", api.set(action[1])])
        elif kind == "get":
            st, values = api.get(api.outputs)
            calls.append(["get", st, all(math.isfinite(v) for v in values)])
        elif kind == "values":
            st, values = api.get([api.vr(n) for n in action[1]])
            calls.append(["values", st, values])
        elif kind == "get_vr":
            st, values = api.get([action[1]])
            calls.append(["get_vr", st])
        elif kind == "save":
            calls.append(["save", api.save()])
        elif kind == "restore":
            calls.append(["restore", api.restore()])
        elif kind == "checkpoint":
            last = next(call[1] for call in reversed(calls) if call[0] == "step")
            calls.append(["save", api.save()] if last == 0 else ["restore", api.restore()])
        if calls[-1][1] >= 4:
            break
    if not any(call[1] >= 4 for call in calls):  # the standard forbids calls after fmi2Fatal
        api.close()
    return calls


def run(path: str, script: dict, folder: str, md) -> dict:
    log: list[str] = []
    calls = play(FmpyApi(folder, md, log), script)
    return {"name": script["name"], "calls": calls, "log": log}


def main() -> None:
    path, scripts = sys.argv[1], json.load(open(sys.argv[2]))
    md = read_model_description(path)
    folder = extract(path)
    for script in scripts:
        print(json.dumps(run(path, script, folder, md)), flush=True)


if __name__ == "__main__":
    main()
