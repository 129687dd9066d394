"""Child-process driver for robustness tests: run FMI call scripts, report statuses and logs.

    python tests/fmu_driver.py FMU_PATH SCRIPTS_JSON

Each script is ``{"name", "start": {var: value}, "stop": float | null, "actions": [...]}`` with
actions ``["step", t, h]``, ``["set", {var: value}]``, ``["get"]`` (all outputs; records whether
they are finite), ``["values", [var, ...]]`` (records the values), ``["get_vr", vr]``,
``["save"]``, ``["restore"]``, ``["checkpoint"]`` (after an accepted step save the state, after a
refused one restore it: FMI 2.0 allows nothing else to go on after fmi2Discard). A fresh instance runs each
script; the driver prints one JSON line per script: the status of every call and the FMU's log.
Running in a child process means a crash of the host would show as a dead child, not a dead
test session.
"""
from __future__ import annotations

import ctypes
import json
import math
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

STATUS = ["ok", "warning", "discard", "error", "fatal"]


def run(path: str, script: dict, folder: str, md) -> dict:
    log: list[str] = []

    def logger(env, name, status, category, message):
        log.append(f"{STATUS[status]}: {message.decode()}")

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    variables = {v.name: v for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="test")
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    fn, c = slave._functions, slave.component
    calls: list[list] = []

    def setv(values: dict) -> int:
        worst = 0
        for name, value in values.items():
            var = variables[name]
            vr = (ctypes.c_uint * 1)(var.valueReference)
            if var.type == "Real":
                st = fn["fmi2SetReal"](c, vr, 1, (ctypes.c_double * 1)(value))
            elif var.type == "Boolean":
                st = fn["fmi2SetBoolean"](c, vr, 1, (ctypes.c_int * 1)(int(value)))
            else:
                st = fn["fmi2SetString"](c, vr, 1, (ctypes.c_char_p * 1)(str(value).encode()))
            worst = max(worst, st)
        return worst

    def get(vrs) -> tuple[int, list[float]]:
        out = (ctypes.c_double * len(vrs))()
        st = fn["fmi2GetReal"](c, (ctypes.c_uint * len(vrs))(*vrs), len(vrs), out)
        return st, list(out)

    stop = script.get("stop")
    calls.append(["setup", fn["fmi2SetupExperiment"](c, 0, 0.0, 0.0, stop is not None,
                                                     stop or 0.0)])
    calls.append(["enter", fn["fmi2EnterInitializationMode"](c)])
    calls.append(["start", setv(script.get("start", {}))])
    calls.append(["exit", fn["fmi2ExitInitializationMode"](c)])
    state = ctypes.c_void_p()
    for action in script.get("actions", []) if calls[-1][1] < 3 else []:
        kind = action[0]
        if kind == "step":
            calls.append(["step", fn["fmi2DoStep"](c, action[1], action[2], 1)])
        elif kind == "set":
            calls.append(["set", setv(action[1])])
        elif kind == "get":
            st, values = get(outputs)
            calls.append(["get", st, all(math.isfinite(v) for v in values)])
        elif kind == "values":
            st, values = get([variables[n].valueReference for n in action[1]])
            calls.append(["values", st, values])
        elif kind == "get_vr":
            st, values = get([action[1]])
            calls.append(["get_vr", st])
        elif kind == "save":
            calls.append(["save", fn["fmi2GetFMUstate"](c, ctypes.byref(state))])
        elif kind == "restore":
            calls.append(["restore", fn["fmi2SetFMUstate"](c, state)])
        elif kind == "checkpoint":
            last = next(call[1] for call in reversed(calls) if call[0] == "step")
            if last == 0:
                calls.append(["save", fn["fmi2GetFMUstate"](c, ctypes.byref(state))])
            else:
                calls.append(["restore", fn["fmi2SetFMUstate"](c, state)])
        if calls[-1][1] >= 4:
            break
    fatal = any(call[1] >= 4 for call in calls)
    if not fatal:  # the standard forbids further calls after fmi2Fatal
        fn["fmi2Terminate"](c)
        slave.freeInstance()
    return {"name": script["name"], "calls": calls, "log": log}


def main() -> None:
    path, scripts = sys.argv[1], json.load(open(sys.argv[2]))
    md = read_model_description(path)
    folder = extract(path)
    for script in scripts:
        print(json.dumps(run(path, script, folder, md)), flush=True)


if __name__ == "__main__":
    main()
