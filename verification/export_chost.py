"""One variant of the SSP as a plan for the C host's system mode, and running it there.

    python -m verification.interop export c-host [--ssp S] [--case C] [--stop 20] [--step 1e-3]
                                                 [--out build/c-host]

writes ``DIR/<case>.plan`` and the case's FMUs beside it, for

    env -i build/hosts/fmi2host --system DIR/<case>.plan --output-file OUT.csv

(tests/hosts/fmi2host.c, ``make c-host``; the plan's format is described there). The plan is
lowered from the SSD and the FMUs' model descriptions as our master plans its run
(``cosim.CoSimulation``, Gauss-Seidel): the FMUs in the master's feedthrough order, each
component's parameter-set values as typed start values (Real, Integer, Boolean, String, in the
order ``FmuInstance.set_start_values`` sets them), and the exchange as our master's
``GaussSeidel.exchange`` makes it: per FMU in order, its feedthrough inputs set from the outputs
already read at t_n, then its outputs read (one call per type); then every input no output
depends on. Transfers are batched per FMU and type as the master's, inputs in the order of their
sources. The recorded columns are the master's (every numeric output) plus, read back from the
FMU, the connected inputs of the components in ``probe`` (what the Plant got in each step).
The C host has no Python: it is run with an empty environment (``env -i``).
"""
from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: fmi2host's plan format version (tests/hosts/fmi2host.c, system mode).
PLAN_VERSION = 2
#: The plan's type of each FMI type (an Enumeration is set and read as an Integer).
PLAN_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer",
              "Boolean": "Boolean", "String": "String"}


def _start_value(var, value) -> str:
    """The plan's text of a start value, converted as ``FmuInstance.set_start_values`` does."""
    from cosim.fmu import enumeration_value
    if var.type == "Real":
        return repr(float(value))
    if var.type == "Enumeration":
        return str(enumeration_value(var, value))
    if var.type == "Integer":
        return str(int(value))
    if var.type == "Boolean":
        return "true" if int(value) else "false"
    text = str(value)
    if "\n" in text or "\r" in text or text != text.strip():
        raise ValueError(f"{var.name}: a String start value with line breaks or surrounding "
                         "blanks cannot be written in a plan")
    return text


def plan(system, start: float, stop: float, step: float, fmu_paths: dict[str, str] | None = None,
         probe: tuple[str, ...] = ("Plant",), record: list[str] | None = None) -> str:
    """The plan text of ``system`` (``fmu_paths``: component -> path in the plan, default the
    FMU's own path; ``record``: the CSV's columns, default our master's and the probes)."""
    from cosim import CoSimulation
    from cosim.algorithm import GaussSeidel, feedthrough_inputs
    from cosim.fmu import NUMERIC
    sim = CoSimulation(system, algorithm=GaussSeidel())  # reads the model descriptions only
    paths = fmu_paths or {n: str(c.source) for n, c in system.components.items()}
    lines = [f"fmi2host-plan {PLAN_VERSION}",
             f"# case {system.name}: lowered by verification/export_chost.py from the SSD",
             f"experiment {start!r} {stop!r} {step!r}"]
    lines += [f"fmu {name} {paths[name]}" for name in sim.order]
    for name in sim.order:
        variables = sim.fmus[name].variables
        for pname, value in system.components[name].parameters.items():
            var = variables[pname]
            lines.append(f"start {name} {PLAN_TYPES[var.type]} {pname} "
                         f"{_start_value(var, value)}")
    index = {c: i for i, c in enumerate(sim.columns)}

    def writes(name, select):
        fmu, out = sim.fmus[name], []
        incoming = [c for c in system.connections if c.end_element == name
                    and select(c.end_connector)]
        for kind in (*NUMERIC, "String"):
            batch = [c for c in incoming if fmu.variables[c.end_connector].type == kind]
            if kind == "String" and batch:
                raise ValueError(f"{name}: String connections cannot be run by fmi2host")
            batch.sort(key=lambda c: index[f"{c.start_element}.{c.start_connector}"])
            if batch:
                out.append(f"set {name} {PLAN_TYPES[kind]} " + " ".join(
                    f"{c.end_connector}={c.start_element}.{c.start_connector}" for c in batch))
        return out

    through = {name: feedthrough_inputs(sim.fmus[name]) for name in sim.order}
    lines.append("# exchange (Gauss-Seidel): feedthrough inputs, outputs; then the other inputs")
    for name in sim.order:
        lines += writes(name, through[name].__contains__)
        for kind, names, _ in sim.transfers.reads(name):
            if kind == "String":
                raise ValueError(f"{name}: String outputs cannot be read by fmi2host")
            lines.append(f"get {name} {PLAN_TYPES[kind]} " + " ".join(names))
    for name in sim.order:
        lines += writes(name, lambda port, early=through[name]: port not in early)
    probes = [f"{c.end_element}.{c.end_connector}" for c in system.connections
              if c.end_element in probe]
    lines.append("record " + " ".join(sim.record_columns + probes if record is None else record))
    lines.append("end")  # the host refuses a plan without it: a truncated file is not run
    return "\n".join(lines) + "\n"


def export(ssp: Path | str, case: str, out: Path | str, stop: float, step: float,
           overrides: dict | None = None, record: list[str] | None = None) -> Path:
    """Write ``out/<case>.plan`` and the case's FMUs beside it; return the plan's path
    (``overrides`` as in ``verification.export_cofmupy.stage``, ``record`` as in ``plan``)."""
    from verification.export_cofmupy import stage
    system, out = stage(ssp, case, out, overrides), Path(out)
    text = plan(system, system.experiment.start_time, stop, step,
                {n: c.source.name for n, c in system.components.items()}, record=record)
    path = out / f"{case}.plan"
    path.write_text(text)
    return path


def holds(text: str, value) -> bool:
    """Whether ``text``, a start value as ``run`` reads it back, is the parameter-set ``value``
    (a Boolean as "true"/"false", a Real to the bit)."""
    if isinstance(value, bool):
        return text == ("true" if value else "false")
    if isinstance(value, str):
        return text == value
    return float(text) == value


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """fmi2host's CSV (a quoted header, then numbers) as ``{column: array}``."""
    with open(path) as f:
        header = [h.strip().strip('"') for h in f.readline().strip().split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, i] for i, h in enumerate(header)}


def run(host: Path | str, plan_file: Path | str, out: Path | str, timeout: float = 3600,
        **options) -> tuple[dict[str, np.ndarray], dict[str, str], float]:
    """Run the plan in the C host with an empty environment (``env -i``); (columns, start
    values read back after the run ``{"Component.variable": text}``, wall time in s from the
    call to its return). ``options``: ``stop``/``step`` (s) override the plan's."""
    plan_file, out = Path(plan_file).resolve(), Path(out).resolve()
    read_back = out.with_suffix(".start-values.tsv")
    cmd = [str(Path(host).resolve()), "--system", str(plan_file), "--output-file", str(out),
           "--start-values-out", str(read_back)]
    flags = {"stop": "--stop-time", "step": "--output-interval"}
    for key, value in options.items():
        cmd += [flags[key], repr(float(value))]
    start = time.perf_counter()
    proc = subprocess.run(cmd, env={}, cwd=plan_file.parent, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    if proc.returncode:
        raise RuntimeError(f"fmi2host --system {plan_file.name} failed (exit status "
                           f"{proc.returncode}): {proc.stderr.strip()[-2000:]}")
    values = {}
    for line in read_back.read_text().splitlines():
        name, _, text = line.split("\t", 2)
        values[name] = text
    return read_csv(out), values, wall
