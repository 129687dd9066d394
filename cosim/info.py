"""What a system holds, without running it: ``python -m cosim info SYSTEM [--json]``.

``describe(path)`` reads every variant of an ``.ssp`` or folder (each ``.ssd``; an ``.ssd`` file
is its one variant) and the model descriptions of their FMUs, and returns a dict: the variants
with their default experiment, the FMUs (file, model, its log categories), every parameter of
every FMU with its unit, its start value and the value each variant's parameter sets give it,
the connections and the step order of the Gauss-Seidel algorithm. ``text(info)`` lays it out for
the console. Nothing is instantiated.
"""
from __future__ import annotations

from pathlib import Path

from .algorithm import evaluation_order
from .fmu import FmuInstance, unit_of
from .ssd import (SystemDescriptionError, _extract, display, locate_ssd,
                  read_system_description)


def variants(path: Path | str) -> list[str]:
    """The variant names of a system: the ``.ssd`` files of an ``.ssp`` or folder
    (``SystemStructure`` first), or the one an ``.ssd`` file is."""
    path = Path(path)
    if path.is_file() and path.suffix == ".ssd":
        return [path.stem]
    if not path.exists():
        raise SystemDescriptionError([f"system description {path} does not exist"])
    if path.is_file():
        locate_ssd(path, None) if path.suffix != ".ssp" else None  # refuses other files
        folder = _extract(path)
    else:
        folder = path
    names = sorted(p.stem for p in folder.glob("*.ssd"))
    if not names:
        raise SystemDescriptionError([f"{path}: holds no .ssd file (no variant)"])
    return sorted(names, key=lambda n: n != "SystemStructure")


def _value(value):
    return value if isinstance(value, (bool, int, float, str)) else repr(value)


def _start(var):
    """The start value of a model variable as its type (fmpy keeps the XML text)."""
    text = var.start
    if text is None:
        return None
    try:
        if var.type == "Real":
            return float(text)
        if var.type in ("Integer", "Enumeration"):
            return int(text)
        if var.type == "Boolean":
            return str(text).strip() in ("true", "1")
    except ValueError:
        pass
    return str(text)


def describe(path: Path | str) -> dict:
    """The dict described in the module docstring (SystemDescriptionError if a variant or an
    FMU cannot be read)."""
    path = Path(path)
    names = variants(path)
    systems = {v: read_system_description(path, None if path.suffix == ".ssd" else v)
               for v in names}
    fmus: dict[str, FmuInstance] = {}
    problems = []
    for system in systems.values():
        for comp in system.components.values():
            if comp.name not in fmus:
                try:
                    fmus[comp.name] = FmuInstance(comp.name, comp.source)
                except ValueError as exc:
                    problems.append(f"component {comp.name}: {exc}")
    if problems:
        raise SystemDescriptionError(problems)
    first = systems[names[0]]
    out = {"system": str(path), "variants": {}, "fmus": {}, "parameters": [],
           "connections": [str(c) for c in first.connections], "order": None}
    for v, system in systems.items():
        exp = system.experiment
        entry = {"file": display(system.path), "start": exp.start_time, "stop": exp.stop_time,
                 "step": exp.step_size}
        if [str(c) for c in system.connections] != out["connections"]:
            entry["connections"] = [str(c) for c in system.connections]
        out["variants"][v] = entry
    for name, fmu in fmus.items():
        md = fmu.model
        causes = [v.causality for v in md.modelVariables]
        out["fmus"][name] = {
            "file": display(fmu.path), "model": md.modelName, "guid": md.guid,
            "parameters": causes.count("parameter"), "inputs": causes.count("input"),
            "outputs": causes.count("output"), "log_categories": fmu.log_categories}
        for var in md.modelVariables:
            if var.causality != "parameter":
                continue
            values = {}
            for v, system in systems.items():
                comp = system.components.get(name)
                if comp is not None and var.name in comp.parameters:
                    values[v] = _value(comp.parameters[var.name])
            out["parameters"].append({
                "name": f"{name}.{var.name}", "type": var.type, "unit": unit_of(var),
                "start": _start(var),
                "variants": values})
    try:
        out["order"] = evaluation_order(first, {n: fmus[n] for n in first.components})
    except SystemDescriptionError as exc:
        out["order"] = None
        out["order_problem"] = exc.problems[0]
    return out


def _show(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def text(info: dict) -> str:
    """``describe``'s dict for the console."""
    lines = [f"system {info['system']}", "", f"variants ({len(info['variants'])}):"]
    for v, e in info["variants"].items():
        lines.append(f"  {v:24s} start {_show(e['start'])} s, stop {_show(e['stop'])} s, "
                     f"step {_show(e['step'])} s" + (", its own connections"
                                                      if "connections" in e else ""))
    lines += ["", f"FMUs ({len(info['fmus'])}):"]
    for name, f in info["fmus"].items():
        lines.append(f"  {name}: {f['model']} ({f['file']}), {f['parameters']} parameters, "
                     f"{f['inputs']} inputs, {f['outputs']} outputs; log categories: "
                     f"{', '.join(f['log_categories']) or 'none'}")
    variant_names = list(info["variants"])
    lines += ["", f"parameters ({len(info['parameters'])}; per variant the value its "
              "parameter sets give, '.' where the start value applies):"]
    header = ["name", "unit", "start", *variant_names]
    rows = [[p["name"], p["unit"] or "", _show(p["start"]),
             *[_show(p["variants"][v]) if v in p["variants"] else "." for v in variant_names]]
            for p in info["parameters"]]
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    for r in [header, *rows]:
        lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
    lines += ["", f"connections ({len(info['connections'])}):"]
    lines += [f"  {c}" for c in info["connections"]]
    for v, e in info["variants"].items():
        if "connections" in e:
            lines += [f"connections of {v}:"] + [f"  {c}" for c in e["connections"]]
    lines += ["", "step order (gauss-seidel, feedthrough sources first): "
              + (" -> ".join(info["order"]) if info["order"] else info.get("order_problem", ""))]
    return "\n".join(lines)
