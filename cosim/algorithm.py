"""The master algorithm: fixed-step co-simulation of the FMUs of an SSP system.

One communication step from t_n = t0 + n h (time is never accumulated):

1. *Outputs at t_n*: the FMUs in feedthrough order (a topological order of "input depends on
   that FMU's output through direct feedthrough"); each gets its feedthrough inputs from the
   outputs already read at t_n, then its outputs are read. The controller thus sees the plant
   state and the reference of the same instant: no hidden one-step delay.
2. *Remaining inputs*: every input no output depends on (the plant's actuation) is set.
3. The recorder gets the row of t_n.
4. Every FMU steps from t_n to t_n + h.

A cycle of feedthrough dependencies is an algebraic loop and is refused before anything runs,
as is every inconsistency between the system description and the FMUs' model descriptions.
"""
from __future__ import annotations

import graphlib
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .fmu import FmiError, FmuInstance
from .ssd import SystemDescription, SystemDescriptionError


@dataclass
class _Inputs:
    """A batch of inputs of one FMU and where in the output vector their values come from."""

    names: list[str]
    source: np.ndarray  # indices into CoSimulation.outputs

    def bind(self, fmu: FmuInstance, outputs: np.ndarray):
        """A no-argument function that gathers the batch from ``outputs`` and sets it on the
        instantiated ``fmu`` (None if the batch is empty). Call once per run."""
        if not self.names:
            return None
        buffer = np.zeros(len(self.names))
        transfer = fmu.real_transfer("fmi2SetReal", self.names, buffer)
        take, source = np.take, self.source

        def push():
            take(outputs, source, out=buffer)
            transfer()
        return push


def feedthrough_inputs(fmu: FmuInstance) -> set[str]:
    """Names of the inputs some output depends on (all inputs if dependencies are not given)."""
    inputs = {v.name for v in fmu.model.modelVariables if v.causality == "input"}
    needed: set[str] = set()
    for unknown in fmu.model.outputs:
        deps = unknown.dependencies
        needed |= inputs if deps is None else {d.name for d in deps if d.name in inputs}
    return needed


def check_against_models(system: SystemDescription, fmus: dict[str, FmuInstance]) -> list[str]:
    """Problems between the SSD and the model descriptions, one line each (empty if none)."""
    problems = []
    for name, comp in system.components.items():
        variables = fmus[name].variables
        for port in comp.connectors:
            var = variables.get(port.name)
            if var is None:
                problems.append(f"{name}: connector {port.name!r} is not a variable of "
                                f"{comp.source.name}")
            elif var.causality != port.kind or var.type != port.type:
                problems.append(f"{name}.{port.name}: the SSD says {port.kind} {port.type}, "
                                f"the FMU says {var.causality} {var.type}")
        for pname in comp.parameters:
            var = variables.get(pname)
            if var is None:
                problems.append(f"{name}: parameter set names {pname!r}, which is not a "
                                f"variable of {comp.source.name}")
            elif var.causality not in ("parameter", "input") or var.variability == "constant":
                problems.append(f"{name}.{pname}: parameter set gives a value to a "
                                f"{var.variability} {var.causality}, which cannot be set")
    return problems


def evaluation_order(system: SystemDescription, fmus: dict[str, FmuInstance]) -> list[str]:
    """FMU names so that every feedthrough input's source comes first; raise on a loop."""
    graph: dict[str, set[str]] = {name: set() for name in system.components}
    for name, fmu in fmus.items():
        through = feedthrough_inputs(fmu)
        for c in system.connections:
            if c.end_element == name and c.end_connector in through:
                graph[name].add(c.start_element)
    try:
        return list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as exc:
        cycle = " -> ".join(exc.args[1])
        raise SystemDescriptionError(
            [f"algebraic loop: direct feedthrough around {cycle}"]) from None


class CoSimulation:
    """A ready-to-run co-simulation of a system description.

    Parameters
    ----------
    system : SystemDescription
        From ``cosim.ssd.read_system_description``.
    record : list of str, optional
        ``"Component.variable"`` names to record; default: every output of every FMU.
    """

    def __init__(self, system: SystemDescription, record: list[str] | None = None):
        self.system = system
        self.fmus = {name: FmuInstance(name, comp.source)
                     for name, comp in system.components.items()}
        problems = check_against_models(system, self.fmus)
        if problems:
            raise SystemDescriptionError(problems)
        self.order = evaluation_order(system, self.fmus)
        self._plan(record)

    # -- planning --------------------------------------------------------------------------
    def _plan(self, record: list[str] | None) -> None:
        wanted = {name: [v.name for v in fmu.model.modelVariables if v.causality == "output"]
                  for name, fmu in self.fmus.items()}
        if record is not None:
            self._check_record(record)
            wanted = {name: [r.split(".", 1)[1] for r in record if r.split(".", 1)[0] == name]
                      for name in self.fmus}
        for c in self.system.connections:
            if c.start_connector not in wanted[c.start_element]:
                wanted[c.start_element].append(c.start_connector)
        self.columns, self.units, self._out = [], [], {}
        for name in self.order:
            fmu, first = self.fmus[name], len(self.columns)
            self.columns += [f"{name}.{v}" for v in wanted[name]]
            self.units += [fmu.variables[v].unit or _declared_unit(fmu, v) for v in wanted[name]]
            self._out[name] = (wanted[name], slice(first, len(self.columns)))
        self.outputs = np.zeros(len(self.columns))
        self._record_index = np.arange(len(self.columns)) if record is None else np.array(
            [self.columns.index(r) for r in record], dtype=np.intp)
        self.record_columns = [self.columns[i] for i in self._record_index]
        self.record_units = [self.units[i] for i in self._record_index]
        self._early, self._late = {}, {}
        for name, fmu in self.fmus.items():
            through = feedthrough_inputs(fmu)
            incoming = [c for c in self.system.connections if c.end_element == name]
            self._early[name] = self._inputs(fmu, [c for c in incoming if c.end_connector in through])
            self._late[name] = self._inputs(fmu, [c for c in incoming
                                                  if c.end_connector not in through])

    def _check_record(self, record: list[str]) -> None:
        problems = []
        for r in record:
            comp, _, var = r.partition(".")
            fmu = self.fmus.get(comp)
            if fmu is None or var not in fmu.variables:
                problems.append(f"record: {r!r} is not a Component.variable of this system")
            elif fmu.variables[var].causality != "output":
                problems.append(f"record: {r!r} is not an output")
        if problems:
            raise SystemDescriptionError(problems)

    def _inputs(self, fmu: FmuInstance, connections) -> _Inputs:
        index = {c: i for i, c in enumerate(self.columns)}
        source = np.array([index[f"{c.start_element}.{c.start_connector}"] for c in connections],
                          dtype=np.intp)
        fmu.value_references([c.end_connector for c in connections])  # KeyError names unknowns
        return _Inputs([c.end_connector for c in connections], source)

    # -- running ---------------------------------------------------------------------------
    def initialize(self, start: float, stop: float) -> None:
        """Instantiate every FMU, apply the parameter sets, leave initialization mode."""
        for name in self.order:
            fmu = self.fmus[name]
            fmu.instantiate()
            fmu.setup(start, stop)
            fmu.set_start_values(self.system.components[name].parameters)
        for name in self.order:
            self.fmus[name].call("fmi2ExitInitializationMode")
        self._bind()

    def _bind(self) -> None:
        """Prepare the per-step calls, in order: per FMU (feedthrough order) set its
        feedthrough inputs, then read its outputs into its slice of ``self.outputs``; then set
        every remaining input. ``self.calls`` lists them as (FMU, kind, function)."""
        self.calls = []
        for name in self.order:
            fmu = self.fmus[name]
            push = self._early[name].bind(fmu, self.outputs)
            if push is not None:
                self.calls.append((name, "set", push))
            names, where = self._out[name]
            self.calls.append((name, "get", fmu.real_transfer("fmi2GetReal", names,
                                                               self.outputs[where])))
        for name in self.order:
            push = self._late[name].bind(self.fmus[name], self.outputs)
            if push is not None:
                self.calls.append((name, "set", push))
        self.steppers = [(name, self.fmus[name].stepper()) for name in self.order]

    def exchange(self) -> None:
        """Steps 1 and 2 of the module docstring at the current communication point."""
        for _, _, call in self.calls:
            call()

    def do_step(self, t: float, h: float) -> None:
        """Step 4: advance every FMU from t over h."""
        for _, step in self.steppers:
            step(t, h)

    def run(self, stop: float | None = None, step: float | None = None,
            start: float | None = None, recorder=None,
            progress: Callable[[int, int], None] | None = None):
        """Initialize, run from start to stop with a fixed step, record, free the FMUs.

        Defaults come from the SSD's DefaultExperiment. On an FMI failure the recorder is closed
        with ``complete = False`` and the failing FMU, time and message, and FmiError is raised.
        Returns the recorder.
        """
        exp = self.system.experiment
        start = exp.start_time if start is None else start
        stop = exp.stop_time if stop is None else stop
        step = exp.step_size if step is None else step
        check_run_arguments(start, stop, step)
        n_steps = int(round((stop - start) / step))
        if recorder is not None:
            recorder.open(self.record_columns, self.record_units)
        status = {"complete": False, "start": start, "stop": stop, "step": step}
        n, t = 0, start
        try:
            self.initialize(start, stop)
            for n in range(n_steps + 1):
                t = start + n * step
                self.exchange()
                if recorder is not None:
                    recorder.record(t, self.outputs[self._record_index])
                if progress is not None:
                    progress(n, n_steps)
                if n < n_steps:
                    self.do_step(t, step)
            status["complete"] = True
        except FmiError as exc:
            if exc.time is None or exc.function != "fmi2DoStep":
                exc.time = t  # the communication point at which the call failed
            status.update(failed_component=exc.component, function=exc.function,
                          time=exc.time, message=str(exc))
            raise
        finally:
            status["last_time"] = start + n * step
            if recorder is not None:
                recorder.close(status)
            self.close()
        return recorder

    def close(self) -> None:
        """Terminate and free every FMU instance."""
        for fmu in self.fmus.values():
            fmu.close()


def _declared_unit(fmu: FmuInstance, name: str) -> str:
    declared = fmu.variables[name].declaredType
    return getattr(declared, "unit", "") or ""


def check_run_arguments(start: float, stop: float, step: float) -> None:
    """Raise ValueError unless step > 0 and stop > start, all finite."""
    for name, value in (("start", start), ("stop", stop), ("step", step)):
        if value is None or not np.isfinite(value):
            raise ValueError(f"{name} = {value!r}: must be a finite number of seconds")
    if step <= 0:
        raise ValueError(f"step = {step!r}: must be > 0 s")
    if stop <= start:
        raise ValueError(f"stop = {stop!r}: must be > start = {start!r} s")
    if abs((stop - start) / step - round((stop - start) / step)) > 1e-6:
        raise ValueError(f"stop - start = {stop - start!r} s is not a whole number of "
                         f"steps of {step!r} s")
