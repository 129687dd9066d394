"""What moves between the FMUs at a communication point: the plan of the data and its calls.

``Transfers(system, fmus, order, record)`` decides what is read (only the outputs that are
recorded or connected: an output read from an FMU may cost it work, a diagnostic computed on
demand, so nothing else is asked for) and where it goes: one float64 vector ``outputs`` holding
every numeric output read (Real, Integer, Enumeration and Boolean as numbers), String outputs in
a list apart (``strings``). ``read_calls(name)`` and ``write_calls(name, select)`` are the
prepared, batched FMI transfers of one FMU, which an algorithm (``cosim.algorithm``) orders into
its exchange. Knows nothing of the order of the calls nor of time.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from . import kernel
from .fmu import NUMERIC, FmuInstance, unit_of
from .ssd import SystemDescription, SystemDescriptionError


class Transfers:
    """The outputs vector and the prepared transfers of a system's FMUs (module docstring).

    Parameters
    ----------
    system : SystemDescription
        Its connections say which inputs are set from which outputs.
    fmus : dict of str to FmuInstance
        The system's FMUs by component name (instantiated before any call is prepared).
    order : list of str
        The components in the algorithm's order: the columns follow it.
    record : list of str, optional
        ``"Component.variable"`` outputs to record; default: every numeric output of every FMU.
    """

    def __init__(self, system: SystemDescription, fmus: dict[str, FmuInstance],
                 order: list[str], record: list[str] | None = None):
        self.system, self.fmus, self.order = system, fmus, order
        self._plan(record)

    def _plan(self, record: list[str] | None) -> None:
        numeric = set(NUMERIC)
        if record is None:
            wanted = {name: [v.name for v in fmu.model.modelVariables
                             if v.causality == "output" and v.type in numeric]
                      for name, fmu in self.fmus.items()}
        else:
            self._check_record(record)
            wanted = {name: [r.split(".", 1)[1] for r in record if r.split(".", 1)[0] == name]
                      for name in self.fmus}
        for c in self.system.connections:
            if c.start_connector not in wanted[c.start_element]:
                wanted[c.start_element].append(c.start_connector)
        self.columns, self.units, self.string_columns = [], [], []
        self._reads: dict[str, list] = {}
        for name in self.order:
            fmu, reads = self.fmus[name], []
            for kind in (*NUMERIC, "String"):
                names = [v for v in wanted[name] if fmu.variables[v].type == kind]
                if not names:
                    continue
                target = self.string_columns if kind == "String" else self.columns
                first = len(target)
                target += [f"{name}.{v}" for v in names]
                if kind != "String":
                    self.units += [unit_of(fmu.variables[v]) for v in names]
                reads.append((kind, names, slice(first, len(target))))
            self._reads[name] = reads
        self.outputs = np.zeros(len(self.columns))
        self.strings: list[bytes] = [b""] * len(self.string_columns)
        self.record_index = np.arange(len(self.columns)) if record is None else np.array(
            [self.columns.index(r) for r in record], dtype=np.intp)
        self.record_all = record is None  # then a row is a plain copy of ``outputs``
        self.record_columns = [self.columns[i] for i in self.record_index]
        self.record_units = [self.units[i] for i in self.record_index]
        self._incoming = {name: [c for c in self.system.connections if c.end_element == name]
                          for name in self.fmus}

    def _check_record(self, record: list[str]) -> None:
        problems = []
        for r in record:
            comp, _, var = r.partition(".")
            fmu = self.fmus.get(comp)
            if fmu is None or var not in fmu.variables:
                problems.append(f"record: {r!r} is not a Component.variable of this system")
            elif fmu.variables[var].causality != "output":
                problems.append(f"record: {r!r} is not an output")
            elif fmu.variables[var].type not in NUMERIC:
                problems.append(f"record: {r!r} is a {fmu.variables[var].type} output; only "
                                "numbers are recorded")
        if len(set(record)) != len(record):
            problems.append("record: a variable is listed twice")
        if problems:
            raise SystemDescriptionError(problems)

    def reads(self, name: str) -> list[tuple]:
        """The planned reads of FMU ``name``: ``(type, variable names, slice of outputs)`` per
        get call, in call order (what ``read_calls`` prepares; an exporter lowers them)."""
        return list(self._reads[name])

    def read_calls(self, name: str) -> list[tuple]:
        """Prepared (name, "get", call) triples reading the FMU's planned outputs into its
        slices of ``outputs`` (and ``strings``). Call after instantiation."""
        fmu, calls = self.fmus[name], []
        for kind, names, where in self._reads[name]:
            if kind == "String":
                call = fmu.string_getter(names, self.strings, list(range(where.start,
                                                                          where.stop)))
            else:
                call = fmu.getter(kind, names, self.outputs[where])
            calls.append((name, "get", call))
        return calls

    def write_calls(self, name: str, select: Callable[[str], bool] | None = None) -> list[tuple]:
        """Prepared (name, "set", call) triples setting the FMU's connected inputs (those for
        which ``select(input name)`` holds, default all) from the outputs they are connected
        to, batched per type. Call after instantiation."""
        fmu, calls = self.fmus[name], []
        connections = [c for c in self._incoming[name]
                       if select is None or select(c.end_connector)]
        numeric_index = {c: i for i, c in enumerate(self.columns)}
        string_index = {c: i for i, c in enumerate(self.string_columns)}
        for kind in (*NUMERIC, "String"):
            batch = [c for c in connections if fmu.variables[c.end_connector].type == kind]
            if not batch:
                continue
            names = [c.end_connector for c in batch]
            keys = [f"{c.start_element}.{c.start_connector}" for c in batch]
            if kind == "String":
                calls.append((name, "set", fmu.string_setter(
                    names, self.strings, [string_index[k] for k in keys])))
                continue
            # inputs in the order of their sources: consecutive sources are one slice copy, and
            # a batch whose sources are one slice of ``outputs`` is set from it, with no copy
            order = sorted(range(len(batch)), key=lambda i: numeric_index[keys[i]])
            names = [names[i] for i in order]
            source = [numeric_index[keys[i]] for i in order]
            runs = _runs(source)
            if len(runs) == 1:
                (first, last), = runs
                calls.append((name, "set", fmu.setter(kind, names,
                                                       self.outputs[first:last])))
                continue
            buffer = np.zeros(len(batch))
            transfer = fmu.setter(kind, names, buffer)
            calls.append((name, "set", _gather(self.outputs, runs, buffer, transfer)))
        return calls


def _runs(index: list[int]) -> list[tuple[int, int]]:
    """``index`` as maximal runs of consecutive numbers, each (first, last + 1)."""
    runs = []
    for i in index:
        if runs and runs[-1][1] == i:
            runs[-1] = (runs[-1][0], i + 1)
        else:
            runs.append((i, i + 1))
    return runs


def _gather(outputs: np.ndarray, runs: list[tuple[int, int]], buffer: np.ndarray, transfer):
    """A no-argument call: copy the slices ``runs`` of ``outputs`` one after the other into
    ``buffer``, then ``transfer()`` (a slice copy costs a fifth of a fancy-index gather)."""
    copies, at = [], 0
    for first, last in runs:
        copies.append((buffer[at:at + last - first], outputs[first:last]))
        at += last - first
    copyto = np.copyto

    def push():
        for target, source in copies:
            copyto(target, source)
        transfer()
    push.compiled = kernel.around(getattr(transfer, "compiled", None), before=[
        kernel.op(kernel.COPY, len(target), target.ctypes.data, source.ctypes.data)
        for target, source in copies], keep=(copies,))
    return push
