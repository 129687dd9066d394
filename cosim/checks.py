"""The system description checked against the FMUs' model descriptions, before anything runs.

``cosim.ssd`` reads an SSD on its own (its syntax, its references, its internal consistency);
what it cannot know without the FMUs is checked here: that every connector and parameter names
a variable of its FMU with the causality, type and unit the SSD says, that connected ports agree,
and that parameter values fit the variables they go to. Every problem is reported at once.
"""
from __future__ import annotations

import dataclasses
import difflib

import numpy as np

from .fmu import FmuInstance, enumeration_value, unit_of
from .ssd import ParameterSource, SystemDescription, display, typed_value

#: SSP value types (from an .ssv) each FMI type accepts.
_SSV_TYPES = {"Real": {"Real"}, "Integer": {"Integer"}, "Boolean": {"Boolean"},
              "String": {"String"}, "Enumeration": {"Enumeration", "Integer"}}


def _same_unit(a: str, a_units: dict, b: str, b_units: dict) -> bool:
    """Declared units agree: equal names, or definitions with equal base-unit exponents, factor
    and offset (FMI 2.0 UnitDefinitions / ssc:Unit). An undeclared unit agrees with any."""
    if not a or not b or a == b:
        return True
    da, db = a_units.get(a), b_units.get(b)
    return da is not None and da == db


def _fmu_units(fmu: FmuInstance) -> dict:
    return {name: None if base is None else
            (base.kg, base.m, base.s, base.A, base.K, base.mol, base.cd, base.rad, base.factor,
             base.offset) for name, base in fmu.units.items()}


def _value_problem(var, value, source) -> str | None:
    """Why ``value`` (from ``source``, a ParameterSource or None) cannot go to ``var``."""
    kind = var.type
    if source is not None and source.type is not None:
        if source.type not in _SSV_TYPES.get(kind, set()):
            return f"ssv:{source.type} given for {kind} variable {var.name}"
        if kind == "Enumeration":
            try:
                enumeration_value(var, value)
            except ValueError as exc:
                return str(exc)
        return None
    ok = {"Real": isinstance(value, (int, float)) and not isinstance(value, bool),
          "Integer": (isinstance(value, int) and not isinstance(value, bool))
          or (isinstance(value, float) and value.is_integer()),
          "Boolean": isinstance(value, (bool, np.bool_)),
          "String": isinstance(value, str),
          "Enumeration": isinstance(value, (int, str)) and not isinstance(value, bool)}
    if not ok.get(kind, False):
        return f"{value!r} ({type(value).__name__}) is not a value for {kind} variable {var.name}"
    return None


def settable(fmu: FmuInstance) -> list[str]:
    """The variables of ``fmu`` a parameter set may give a value to (parameters and inputs
    that are not constant)."""
    return [v.name for v in fmu.model.modelVariables
            if v.causality in ("parameter", "input") and v.variability != "constant"]


def nearest(name: str, component: str, fmu: FmuInstance) -> str:
    """"; nearest: C.a, C.b" (difflib) among the settable variables of ``fmu``, or ""."""
    near = difflib.get_close_matches(name, settable(fmu), n=3, cutoff=0.6)
    return f"; nearest: {', '.join(f'{component}.{n}' for n in near)}" if near else ""


def typed_texts(system: SystemDescription, fmus: dict[str, FmuInstance]):
    """``system`` with every value given as text (``with_parameters(..., texts=True)``, the
    command line's ``--set``) read as its variable's type, as an .ssv value of that type is
    (``typed_value``: xs:double, xs:int, xs:boolean; an Enumeration by item name or number);
    and the problems, one line per value that does not read (dropped from the system, so that
    ``check_against_models`` does not report it again; unknown names are left to it)."""
    problems, components = [], dict(system.components)
    for name, comp in system.components.items():
        texts = {p: s for p, s in comp.parameter_sources.items() if s.text}
        if not texts:
            continue
        parameters, sources = dict(comp.parameters), dict(comp.parameter_sources)
        for pname, source in texts.items():
            var = fmus[name].variables.get(pname)
            if var is None:
                continue
            text = parameters[pname]
            kind = var.type
            try:
                if kind == "Enumeration":
                    value = (typed_value("Integer", text) if text.strip().lstrip("+-").isdigit()
                             else text.strip())
                elif kind in ("Real", "Integer", "Boolean"):
                    value = typed_value(kind, text)
                else:
                    value = text
            except ValueError as exc:
                problems.append(f"{name}.{pname} ({source.origin}): {text!r} {exc}, the type "
                                f"of {kind} variable {pname}")
                del parameters[pname], sources[pname]  # reported once, here
                continue
            parameters[pname] = value
            sources[pname] = ParameterSource(kind, None, source.origin)
        components[name] = dataclasses.replace(comp, parameters=parameters,
                                               parameter_sources=sources)
    return dataclasses.replace(system, components=components), problems


def check_against_models(system: SystemDescription, fmus: dict[str, FmuInstance]) -> list[str]:
    """Problems between the SSD and the model descriptions, one line each (empty if none).

    Connected ports must have the same FMI type and agreeing declared units (no conversion is
    made; see ``_same_unit``); an SSD connector's type and unit must be the FMU's; a parameter
    value must fit its variable's type (an .ssv element type strictly: ssv:Boolean for a Real is
    refused), may not go to an input that a connection also sets, and connections may not end
    at a fixed or constant parameter (which cannot change while the FMUs run)."""
    problems = []
    units = {name: _fmu_units(fmu) for name, fmu in fmus.items()}
    for name, comp in system.components.items():
        variables = fmus[name].variables
        for port in comp.connectors:
            var = variables.get(port.name)
            if var is None:
                problems.append(f"{name}: connector {port.name!r} is not a variable of "
                                f"{display(comp.source)}")
                continue
            if var.causality != port.kind or (port.type is not None and var.type != port.type):
                problems.append(f"{name}.{port.name}: the SSD says {port.kind} "
                                f"{port.type or ''}".rstrip() + f", the FMU says "
                                f"{var.causality} {var.type}")
            if port.unit is not None and not _same_unit(port.unit, system.units,
                                                        unit_of(var), units[name]):
                problems.append(f"{name}.{port.name}: the SSD connector's unit is "
                                f"{port.unit!r}, the FMU's is {unit_of(var)!r}")
        connected = {c.end_connector for c in system.connections if c.end_element == name}
        for pname, value in comp.parameters.items():
            source = comp.parameter_sources.get(pname)
            where = f"{name}.{pname}" + (f" ({source.origin})" if source else "")
            var = variables.get(pname)
            if var is None:
                problems.append(f"{name}: parameter set names {pname!r}, which is not a "
                                f"variable of {display(comp.source)}"
                                + (f" ({source.origin})" if source else "")
                                + nearest(pname, name, fmus[name]))
                continue
            if var.causality not in ("parameter", "input") or var.variability == "constant":
                problems.append(f"{where}: parameter set gives a value to a "
                                f"{var.variability} {var.causality}, which cannot be set")
                continue
            if pname in connected:
                problems.append(f"{where}: parameter set gives a value to an input that a "
                                "connection also sets; remove one of the two")
            why = _value_problem(var, value, source)
            if why is not None:
                problems.append(f"{where}: {why}")
            if (source is not None and source.unit is not None
                    and not _same_unit(source.unit, system.units, unit_of(var), units[name])):
                problems.append(f"{where}: the value's unit is {source.unit!r}, the FMU's is "
                                f"{unit_of(var)!r}")
    for c in system.connections:
        start = fmus[c.start_element].variables.get(c.start_connector)
        end = fmus[c.end_element].variables.get(c.end_connector)
        if start is None or end is None:
            continue  # reported above
        if start.type != end.type and {start.type, end.type} != {"Integer", "Enumeration"}:
            problems.append(f"connection {c}: connects {start.type} to {end.type}")
        if not _same_unit(unit_of(start), units[c.start_element], unit_of(end),
                          units[c.end_element]):
            problems.append(f"connection {c}: units differ, {unit_of(start)!r} -> "
                            f"{unit_of(end)!r} (the master converts no units)")
        if end.causality == "parameter" and end.variability != "tunable":
            problems.append(f"connection {c}: {c.end_element}.{c.end_connector} is a "
                            f"{end.variability} parameter, which cannot change while the FMUs "
                            "run; connect an input, or give the value in a parameter set")
    return problems
