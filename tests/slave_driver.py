"""The robustness scripts of ``fmu_driver`` run on the Python slave classes themselves, in
process, with no FMU built: the FMU plumbing (``fmus.common.slave``) as pythonfmu's C++ layer
calls it, in milliseconds instead of a build (the fast kill set of ``make mutation
SCOPE=plumbing``, docs/testing.md).

What pythonfmu 0.7's wrapper does around each call, and so ``SlaveApi`` too: it instantiates
the class with ``instance_name``; a Python exception becomes fmi2Fatal, ``do_step`` returning
False becomes fmi2Discard; after every call it hands the log queue (``Fmi2Slave.log``) to the
FMI logger, here ``"<status>: <message>"`` lines as ``fmu_driver`` writes them. The FMU state is
the Python object ``_get_fmu_state`` returns (as the wrapper keeps it), and serialization goes
through ``_fmu_state_to_bytes`` / ``_fmu_state_from_bytes``.
"""
from __future__ import annotations

import importlib

from pythonfmu import Fmi2Causality

from fmu_driver import STATUS, play

OK, DISCARD, FATAL = 0, 2, 4
#: the block classes, by model identifier (as fmus.build.FMUS, without building anything)
MODULES = {"Plant": "fmus.plant.plant", "Controller": "fmus.controller.controller",
           "Trajectory": "fmus.trajectory.trajectory",
           "Disturbance": "fmus.disturbance.disturbance"}


def slave_class(identifier: str):
    """The ArraySlave subclass of one FMU, imported from the source tree."""
    return getattr(importlib.import_module(MODULES[identifier]), identifier)


class SlaveApi:
    """The calls of ``fmu_driver.FmpyApi`` on one fresh Python instance of ``cls``."""

    def __init__(self, cls, log: list[str]):
        self.slave = cls(instance_name="test")
        self._log = log
        self.variables = {v.name: v for v in self.slave.vars.values()}
        self.outputs = [vr for vr, v in self.slave.vars.items()
                        if v.causality == Fmi2Causality.output]
        self._state = None

    def _call(self, method, *args):
        """(status, result) of one call as the wrapper reports it; the log handed on."""
        try:
            result = method(*args)
            status = OK
        except Exception:
            result, status = None, FATAL
        for message in self.slave.log_queue:
            self._log.append(f"{STATUS[int(message.status)]}: {message.msg}")
        self.slave.log_queue.clear()
        return status, result

    def vr(self, name: str) -> int:
        return self.variables[name].value_reference

    def setup(self, stop) -> int:
        return self._call(self.slave.setup_experiment, 0.0, stop, None)[0]

    def enter(self) -> int:
        return self._call(self.slave.enter_initialization_mode)[0]

    def exit(self) -> int:
        return self._call(self.slave.exit_initialization_mode)[0]

    def set(self, values: dict) -> int:
        worst = OK
        for name, value in values.items():
            var = self.variables[name]
            kind = type(var).__name__  # Real, Boolean, String
            setter = {"Real": self.slave.set_real, "Boolean": self.slave.set_boolean,
                      "String": self.slave.set_string}[kind]
            worst = max(worst, self._call(setter, [var.value_reference], [value])[0])
        return worst

    def get(self, vrs) -> tuple[int, list[float]]:
        status, values = self._call(self.slave.get_real, list(vrs))
        return status, values if values is not None else [0.0] * len(vrs)

    def step(self, t: float, h: float) -> int:
        status, accepted = self._call(self.slave.do_step, t, h)
        return status if status != OK else (OK if accepted else DISCARD)

    def save(self) -> int:
        status, state = self._call(self.slave._get_fmu_state)
        if status == OK:
            self._state = state
        return status

    def restore(self) -> int:
        return self._call(self.slave._set_fmu_state, self._state)[0]

    def close(self) -> None:
        self._call(self.slave.terminate)


def run(identifier: str, script: dict) -> dict:
    """One script on a fresh instance of the FMU ``identifier``: as ``fmu_driver.run``."""
    log: list[str] = []
    calls = play(SlaveApi(slave_class(identifier), log), script)
    return {"name": script["name"], "calls": calls, "log": log}
