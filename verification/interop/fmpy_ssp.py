"""fmpy as an engine of the matrix: ``fmpy.ssp.simulate_ssp(ssp, stop_time, step_size)`` as a
user calls it, and with ``parameter_set=`` (the case's bindings as one fmpy ParameterSet).

fmpy's ``set_value`` cannot set a String ("Unsupported type: String") and its ``do_step`` gives
no hook to see what the Plant received: ``fmpy_spies`` replaces both in
``fmpy.ssp.simulation`` for the duration of one call, and puts fmpy's own back after it.
"""
from __future__ import annotations

import shutil
import tempfile
import time
import zipfile
from contextlib import contextmanager
from pathlib import Path

from .runs import Run, aligned, case_system


@contextmanager
def ssp_with_default(ssp, case: str):
    """The SSP itself if ``case`` is its SystemStructure.ssd, else a temporary copy whose
    SystemStructure.ssd is ``<case>.ssd`` (fmpy's reader reads only that file)."""
    from cosim import read_system_description
    if read_system_description(ssp).name == read_system_description(ssp, case).name:
        yield Path(ssp)
        return
    folder = Path(tempfile.mkdtemp(prefix="interop_ssp_"))
    try:
        copy = folder / Path(ssp).name
        with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(copy, "w") as dst:
            for item in src.infolist():
                if item.filename != "SystemStructure.ssd":
                    dst.writestr(item, src.read(item.filename))
            dst.writestr("SystemStructure.ssd", src.read(f"{case}.ssd"))
        yield copy
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def fmpy_parameter_set(system):
    """The parameter sets bound in ``system`` as one fmpy ParameterSet, named
    ``Component.variable`` as ``fmpy.ssp.simulation.set_parameters`` expects, with typed values
    (a Boolean as a Python bool: fmpy sets ``value != 0.0``)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet
    kinds = {bool: "Boolean", str: "String"}
    params = [Parameter(name=f"{comp}.{name}", type=kinds.get(type(v), "Real"), value=v)
              for comp, c in system.components.items() for name, v in c.parameters.items()]
    return ParameterSet(name="bindings", parameters=params)


@contextmanager
def fmpy_spies(set_strings: bool, initial: dict | None = None):
    """For one simulate_ssp call: record the Plant's ``u.*`` inputs at its first step,
    (``set_strings``) let ``set_value`` set String variables with fmi2SetString, and
    (``initial``: ``{"Component.input": value}``) give each component's first step these
    inputs instead of fmpy's zeros."""
    import fmpy.ssp.simulation as sim
    original_set, original_step = sim.set_value, sim.do_step
    first: dict = {}
    started: set[str] = set()

    def set_value(component, name, value):
        variable = component.variables[name]
        if variable.type == "String":
            component.fmu.setString([variable.valueReference], [str(value)])
        else:
            original_set(component, name, value)

    def do_step(component, t, h):
        if initial is not None and component.name not in started:
            started.add(component.name)
            for c in component.connectors:
                if c.kind == "input":
                    c.value = initial[f"{component.name}.{c.name}"]
        if component.name == "Plant" and not first:
            first.update({c.name: float(c.value) for c in component.connectors
                          if c.kind == "input" and c.name.startswith("u.")})
        return original_step(component, t, h)

    sim.do_step = do_step
    if set_strings:
        sim.set_value = set_value
    try:
        yield first
    finally:
        sim.set_value, sim.do_step = original_set, original_step


def fmpy_typed_values() -> dict[str, str]:
    """What fmpy.ssp.simulation.set_value does with a String and with the text ``"false"``
    (the value fmpy's own .ssv reader returns for a Boolean), on a recording stand-in FMU."""
    from types import SimpleNamespace

    from fmpy.ssp.simulation import set_value
    calls = []
    fmu = SimpleNamespace(**{f"set{t}": (lambda t: lambda vr, v: calls.append((t, v)))(t)
                             for t in ("Real", "Integer", "Boolean", "String")})
    variables = {"mode": SimpleNamespace(type="String", valueReference=0),
                 "enabled": SimpleNamespace(type="Boolean", valueReference=0)}
    component = SimpleNamespace(variables=variables, fmu=fmu)
    try:
        set_value(component, "mode", "SMC")
        string = f"set via {calls[-1][0]}"
    except Exception as exc:  # the message is the measurement
        string = f"raises {str(exc)!r}"
    set_value(component, "enabled", "false")
    return {"String": string, "Boolean": f"sets {calls[-1][1][0]!r}"}


def run_fmpy(ssp, case: str, stop: float, step: float, with_parameter_set: bool,
             initial_inputs: bool = False) -> Run:
    """``fmpy.ssp.simulate_ssp`` on the variant: as a user calls it, or with ``parameter_set``;
    ``initial_inputs``: the first step gets our inputs at t0 instead of zeros (a spy)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    from verification.export_cofmupy import initial_inputs as inputs_at_t0
    system = case_system(ssp, case)
    initial = inputs_at_t0(system, stop) if initial_inputs else None
    with ssp_with_default(ssp, case) as path:
        read = sum(len(e.parameterBindings) for e in read_ssd(str(path)).system.elements)
        pset = fmpy_parameter_set(system) if with_parameter_set else None
        with fmpy_spies(set_strings=with_parameter_set, initial=initial) as first:
            start = time.perf_counter()
            rows = simulate_ssp(str(path), stop_time=stop, step_size=step, parameter_set=pset)
            wall = time.perf_counter() - start
    columns = {n: rows[n] for n in rows.dtype.names}
    result = aligned(rows["time"], columns, step, lag=1, stop=stop)
    typed = fmpy_typed_values()
    facts = {"loads": ("the SSP (SystemStructure.ssd only; another variant needs a copy with "
                       "it renamed)"),
             "order": "none: Jacobi (every component steps, then connections are applied)",
             "recording": (f"row labelled t holds the values at t + h; {len(rows)} fmi2DoStep "
                           f"for {stop:g} s (time += h)"),
             "bindings_read": read}
    if with_parameter_set:
        facts["what"] = "`simulate_ssp(..., parameter_set=...)`"
        facts["strings"] = (f"String: fmpy's set_value {typed['String']}: run with a "
                            "String-capable set_value; Boolean: yes, as a Python bool (the "
                            f".ssv text 'false' {typed['Boolean']})")
        applied = {n: dict(c.parameters) for n, c in system.components.items()}
    else:
        facts["what"] = "`simulate_ssp(ssp, stop_time, step_size)`"
        facts["strings"] = "none set (no parameter is set)"
        applied = {}
    return Run(result, wall, applied, dict(first), facts)
