"""The interop matrix: every FMI engine we can reach, run on one SSP, measured against our master.

    python -m verification.interop [--ssp S] [--case C] [--stop 20] [--step 1e-3] [--short 2]
                                   [--cofmupy-venv build/venv-cofmupy] [--out docs/interop.md]
                                   [--native-ssp build/native/SpaceRobot.ssp]
                                   [--host build/hosts/fmi2host]
    python -m verification.interop export cofmupy [--ssp S] [--case C] [--out build/cofmupy]
    python -m verification.interop export c-host [--ssp S] [--case C] [--out build/c-host]
    python -m verification.interop setup-cofmupy [VENV]     # CoFmuPy's own venv, from PyPI

The first form runs case ``C`` (default ``fsmc-nominal``) in every engine below for ``stop``
seconds at ``step``, prints each run's wall time as it goes (the machine may be shared: the
times are what this run measured) and writes the matrix as Markdown; every cell is computed
here. The engines:

``master``        our master, Gauss-Seidel by direct feedthrough (``cosim.simulate``): the
                  reference of every difference.
``jacobi``        our master's Jacobi schedule: ``cosim.simulate(..., algorithm="jacobi")``.
``libcosim``      libcosim through libcosimpy, the SSP unchanged.
``fmpy``          ``fmpy.ssp.simulate_ssp(ssp, stop_time, step_size)``, as a user calls it.
``fmpy+set``      the documented call with ``parameter_set=``: the case's bindings as one fmpy
                  ParameterSet (names ``Component.variable``), String values through a
                  String-capable ``set_value`` for the duration of the call (fmpy's own raises
                  "Unsupported type: String").
``cofmupy``       CoFmuPy in its own venv, ``Coordinator().start(<exported JSON>)``.
``cofmupy+api``   CoFmuPy with the workaround for what its JSON cannot express
                  (``verification.export_cofmupy``).
``c-host``        the C host tests/hosts/fmi2host.c in system mode (``--system PLAN``, under
                  ``env -i``) with the native FMUs of ``--native-ssp``, from the plan
                  ``verification.export_chost`` lowers from the SSD; if both were built (else
                  the row says what is missing). Its reference is our master with the same
                  native FMUs.

How each difference is explained, by measurement: every engine reports which parameter values
it actually applied; our master is re-run with exactly those values. The difference between
that run and our master on the case is what the unapplied parameters cause; the difference
between the engine and that run is what its schedule causes, and running both again for
``short`` seconds at h and h/2 says whether it is first order in h (a one-step delay halves
with h: ratio 2).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SSP = ROOT / "build" / "SpaceRobot.ssp"
DEFAULT_VENV = ROOT / "build" / "venv-cofmupy"
DEFAULT_NATIVE_SSP = ROOT / "build" / "native" / "SpaceRobot.ssp"
DEFAULT_HOST = ROOT / "build" / "hosts" / "fmi2host"
DEFAULT_OUT = ROOT / "docs" / "interop.md"
#: The compared variable groups: (label, key prefix, unit).
COMPARED = (("Plant.q", "Plant.q.", "m | rad"), ("Controller.u", "Controller.u.", "N | N.m"))
#: Below this, two runs are the same up to rounding (m, rad, N, N.m).
SAME = 1e-9


@dataclass
class Run:
    """One engine run, its rows aligned to t_n = n h (``result["time"]``).

    ``applied``: ``{component: {parameter: value}}`` the engine actually set (None: every
    parameter of the case). ``plant_u0``: the Plant's ``u.*`` inputs at its first fmi2DoStep
    (None: the row t0 of ``result``). ``facts``: cells of the matrix this engine states itself.
    """

    result: dict
    wall: float
    applied: dict | None = None
    plant_u0: dict | None = None
    facts: dict = field(default_factory=dict)


class EngineUnavailable(RuntimeError):
    """The engine cannot run here; the message says why (it becomes the matrix row)."""


# -- comparing ---------------------------------------------------------------------------------
def aligned(labels: np.ndarray, columns: dict, step: float, lag: int, stop: float) -> dict:
    """Rows re-labelled to t_n = n h: ``lag = 1`` when the row labelled t_n holds the values
    after the step to t_n+1 (fmpy.simulate_ssp, CoFmuPy); rows past ``stop`` are dropped."""
    n = np.rint(np.asarray(labels) / step).astype(int) + lag
    keep = n <= int(round(stop / step))
    out = {"time": n[keep] * step}
    out.update({k: np.asarray(v)[keep] for k, v in columns.items() if k != "time"})
    return out


def difference(a: dict, b: dict, prefix: str, step: float) -> float:
    """Largest |a - b| over the variables named ``prefix*`` and the time points both have."""
    ia = np.rint(a["time"] / step).astype(int)
    ib = np.rint(b["time"] / step).astype(int)
    common, pa, pb = np.intersect1d(ia, ib, return_indices=True)
    keys = [k for k in b if k.startswith(prefix)]
    if not len(common) or not keys or any(k not in a for k in keys):
        raise KeyError(f"no common time points or variables {prefix}* to compare")
    return max(float(np.max(np.abs(a[k][pa] - b[k][pb]))) for k in keys)


def first_common(a: dict, b: dict, prefix: str, step: float) -> tuple[float, np.ndarray]:
    """(time, a - b) of the variables ``prefix*`` (in ``b``'s key order) at the first time both
    have."""
    ia = np.rint(a["time"] / step).astype(int)
    ib = np.rint(b["time"] / step).astype(int)
    common, pa, pb = np.intersect1d(ia, ib, return_indices=True)
    keys = [k for k in b if k.startswith(prefix)]
    return float(common[0] * step), np.array([a[k][pa[0]] - b[k][pb[0]] for k in keys])


# -- our master --------------------------------------------------------------------------------
def _system(ssp, case, applied: dict | None = None, overrides: dict | None = None):
    """The case's system description; with only the ``applied`` parameters if given, after
    ``overrides`` (``{"Component.variable": value}``) are laid over the case's."""
    from cosim import read_system_description
    from cosim.ssd import with_parameters
    system = with_parameters(read_system_description(ssp, case), overrides or {})
    if applied is None:
        return system
    comps = {n: dataclasses.replace(c, parameters=dict(applied.get(n, {})))
             for n, c in system.components.items()}
    return dataclasses.replace(system, components=comps)


def run_master(ssp, case: str, stop: float, step: float, applied: dict | None = None,
               overrides: dict | None = None) -> Run:
    """Our master (Gauss-Seidel by feedthrough) on the case, or with only ``applied``."""
    from cosim import CoSimulation, MemoryRecorder
    sim = CoSimulation(_system(ssp, case, applied, overrides))
    order = list(sim.order)
    start = time.perf_counter()
    result = sim.run(stop=stop, step=step, start=0.0, recorder=MemoryRecorder()).result()
    return Run(result, time.perf_counter() - start, applied, facts={
        "loads": "the SSP unchanged (every variant)",
        "strings": ("yes: fmi2SetString / fmi2SetBoolean from the .ssv "
                    "(`FmuInstance.set_start_values`)"),
        "order": "Gauss-Seidel by direct feedthrough: " + ", ".join(order),
        "what": "`cosim.simulate`"})


def run_jacobi(ssp, case: str, stop: float, step: float) -> Run:
    """Our master's Jacobi schedule: every FMU steps with the inputs transferred after the
    previous step, then all outputs are transferred."""
    import cosim
    start = time.perf_counter()
    result = cosim.simulate(ssp, variant=case, stop=stop, step=step, algorithm="jacobi")
    return Run(result, time.perf_counter() - start, facts={
        "loads": "the SSP unchanged (every variant)",
        "what": '`cosim.simulate(..., algorithm="jacobi")`',
        "strings": "yes: fmi2SetString / fmi2SetBoolean from the .ssv",
        "order": "none: Jacobi (every FMU steps, then every output is transferred)"})


def run_libcosim(ssp, case: str, stop: float, step: float) -> Run:
    """libcosim (libcosimpy) on the SSP variant as packed."""
    try:
        import libcosimpy  # noqa: F401
    except ImportError as exc:
        raise EngineUnavailable(f"libcosimpy is not installed ({exc})") from None
    from verification.libcosim_run import run_libcosim as lc
    start = time.perf_counter()
    result = lc(ssp, case, stop, step)
    return Run(result, time.perf_counter() - start, facts={
        "loads": "the SSP unchanged (`<variant>.ssd`)", "what": "libcosimpy",
        "strings": "yes: libcosim's SSP reader sets them from the .ssv",
        "order": "none: Jacobi (fixed_step_algorithm: all FMUs step, then outputs transferred)"})


# -- fmpy.ssp.simulate_ssp ---------------------------------------------------------------------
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
    system = _system(ssp, case)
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


# -- CoFmuPy -----------------------------------------------------------------------------------
#: What CoFmuPy's venv gets from PyPI: CoFmuPy itself (it pins its own fmpy and pythonfmu) and
#: pinocchio for the Plant FMU, at this project's version (the FMUs carry pythonfmu and our
#: packages in their resources, numpy comes with CoFmuPy).
COFMUPY_REQUIREMENTS = ("cofmupy>=1.0,<1.1",)


def cofmupy_requirements() -> list[str]:
    """The pip requirements of CoFmuPy's venv."""
    from importlib.metadata import version
    return [*COFMUPY_REQUIREMENTS, f"pin=={version('pin')}"]


def ensure_cofmupy_venv(venv: Path = DEFAULT_VENV, timeout: float = 900) -> Path:
    """Create CoFmuPy's venv (``python -m venv``, pip from PyPI) unless it is there with the
    same requirements; return its interpreter. EngineUnavailable names what failed."""
    venv = Path(venv)
    python = venv / "bin" / "python"
    reqs = cofmupy_requirements()
    stamp = venv / ".installed"
    if python.is_file() and stamp.is_file() and stamp.read_text().split() == reqs:
        return python
    try:
        if not python.is_file():
            made = subprocess.run([sys.executable, "-m", "venv", str(venv)], capture_output=True,
                                  text=True, timeout=120)
            if made.returncode:
                raise EngineUnavailable(f"python -m venv {venv} failed: {made.stderr.strip()}")
        pip = subprocess.run([str(python), "-m", "pip", "install", "--quiet",
                              "--disable-pip-version-check", *reqs],
                             capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise EngineUnavailable(f"pip install {' '.join(reqs)} timed out after {timeout:g} s "
                                "(no registry?)") from None
    if pip.returncode:
        tail = [ln for ln in pip.stderr.splitlines() if ln.startswith("ERROR")] or \
            pip.stderr.strip().splitlines()[-1:]
        raise EngineUnavailable(f"pip install {' '.join(reqs)} into {venv} failed: "
                                f"{tail[0] if tail else pip.returncode}")
    stamp.write_text("\n".join(reqs) + "\n")
    return python


def cofmupy_python(venv: Path) -> Path:
    """The venv's interpreter, or EngineUnavailable saying how to create it."""
    python = Path(venv) / "bin" / "python"
    if not python.is_file():
        raise EngineUnavailable(f"no CoFmuPy venv at {venv} (`make interop` creates it: "
                                "pip install cofmupy pin)")
    return python


def _cofmupy(python: Path, *args, seed: str = "0", timeout: float = 3600) -> str:
    env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([str(python), "-m", "verification.export_cofmupy", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=timeout)
    if proc.returncode:
        tail = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"CoFmuPy driver {args[0]} failed: {tail}")
    return proc.stdout.strip().splitlines()[-1]


def cofmupy_orders(python: Path, config: Path, seeds=range(8)) -> dict[str, list]:
    """The sequence order CoFmuPy computes for ``config`` under several PYTHONHASHSEEDs."""
    return {str(s): json.loads(_cofmupy(python, "order", config, seed=str(s))) for s in seeds}


def run_cofmupy(ssp, case: str, stop: float, step: float, venv: Path, use_api: bool,
                work: Path | None = None, seed: str = "0", overrides: dict | None = None) -> Run:
    """The exported configuration in CoFmuPy (its venv, PYTHONHASHSEED=``seed``), as documented
    or with the API workaround; ``overrides`` as in ``_system``."""
    from verification.export_cofmupy import export
    python = cofmupy_python(venv)
    folder = Path(work or tempfile.mkdtemp(prefix="interop_cofmupy_"))
    config = export(ssp, case, folder, stop, overrides)
    out = folder / f"{case}-{'api' if use_api else 'json'}-{step:g}-{stop:g}.npz"
    _cofmupy(python, "run", config, "--stop", stop, "--step", step, "--out", out,
             *(["--api"] if use_api else []), seed=seed)
    facts = json.loads(out.with_suffix(".json").read_text())
    with np.load(out) as data:
        columns = {k: data[k] for k in data.files}
    result = aligned(columns["time"], columns, step, lag=1, stop=stop)
    system = _system(ssp, case, overrides=overrides)
    reals = {n: {p: v for p, v in c.parameters.items() if not isinstance(v, (bool, str))}
             for n, c in system.components.items()}
    applied = {n: dict(c.parameters) for n, c in system.components.items()} if use_api else reals
    order = " / ".join(", ".join(group) for group in facts["sequence_order"])
    run = Run(result, facts["wall"], applied, facts["plant_u_first_step"], {
        "loads": (f"needs a conversion: `python -m verification.interop export cofmupy` "
                  f"(CoFmuPy {facts['cofmupy']} JSON)"),
        "recording": "row labelled t holds the values at t + h",
        "initial": "from the exported JSON's `initialization` (without it CoFmuPy starts every "
                   "input at 0)",
        "sequence": order, "pythonfmu": facts["pythonfmu_loaded"],
        "what": "`Coordinator().start(json)`" if not use_api else
                "CoFmuPy API: typed setters before init, `sequence_order` by feedthrough"})
    if work is None:
        shutil.rmtree(folder, ignore_errors=True)
    return run


def integral_gain_off() -> dict:
    """Overrides that make the Controller's error integral negligible: Ki = 1e-9 1/s2 on every
    coordinate (the smallest kind of value it accepts is > 0)."""
    from spacerobot import config as cfg
    return {f"Controller.Ki.{c}": 1e-9 for c in cfg.COORDINATES}


def integral_off(ssp, case: str, stop: float, step: float, venv: Path) -> str:
    """CoFmuPy (API workaround) against our master with the error integral made negligible in
    both: what is left of their difference (a cell of the matrix)."""
    off = integral_gain_off()
    cof = run_cofmupy(ssp, case, stop, step, venv, use_api=True, overrides=off)
    ours = run_master(ssp, case, stop, step, overrides=off)
    dq = difference(cof.result, ours.result, "Plant.q.", step)
    du = difference(cof.result, ours.result, "Controller.u.", step)
    return (f"with Controller.Ki.* = 1e-9 in both runs ({stop:g} s): Δq {_fmt(dq)}, Δu "
            f"{_fmt(du)}, so the rest is the Controller's error integral, which CoFmuPy "
            "advances with the inputs of the step's end (it sets the inputs, then steps)")


# -- a C host with native FMUs -----------------------------------------------------------------
def c_host(host: Path = DEFAULT_HOST, native_ssp: Path = DEFAULT_NATIVE_SSP) -> str | None:
    """Why the C host cannot run the closed loop here (None: it can): ``host`` must be built
    with the system mode (``make c-host``) and ``native_ssp`` exist (``make native``)."""
    missing = []
    if not (Path(host).is_file() and os.access(host, os.X_OK)):
        missing.append(f"no {Path(host).name} at {display_path(host)} (`make c-host`)")
    else:
        usage = subprocess.run([str(host)], env={}, capture_output=True, text=True, timeout=60)
        if "--system" not in usage.stderr:
            missing.append(f"{display_path(host)} has no system mode (`--system`): rebuild it "
                           "(`make c-host`)")
    if not Path(native_ssp).is_file():
        missing.append(f"no {display_path(native_ssp)} (`make native`)")
    return "; ".join(missing) or None


def display_path(path: Path) -> str:
    """``path`` relative to the repository if it is inside it."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def run_c_host(native_ssp, case: str, stop: float, step: float, host: Path = DEFAULT_HOST,
               record: list[str] | None = None) -> Run:
    """The case's plan (``verification.export_chost``; ``record``: its CSV columns, default
    ours) in ``fmi2host --system`` under an empty environment; what it applied is what the host
    read back from the FMUs after the run."""
    from verification import export_chost
    system = _system(native_ssp, case)
    work = Path(tempfile.mkdtemp(prefix="interop_chost_"))
    try:
        plan = export_chost.export(native_ssp, case, work, stop, step, record=record)
        order = [line.split()[1] for line in plan.read_text().splitlines()
                 if line.startswith("fmu ")]
        columns, read_back, wall = export_chost.run(host, plan, work / f"{case}.csv")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    applied, typed = {}, []
    for name, comp in system.components.items():
        for pname, value in comp.parameters.items():
            text = read_back[f"{name}.{pname}"]
            held = export_chost.holds(text, value)
            if held:
                applied.setdefault(name, {})[pname] = value
            if isinstance(value, (bool, str)):
                shown = repr(text) if isinstance(value, str) else text
                typed.append(f"{name}.{pname} = {shown}" + ("" if held else
                                                              f" (the .ssv: {value!r})"))
    facts = {"what": "`fmi2host --system PLAN` (tests/hosts/fmi2host.c, `env -i`), native "
                     "FMUs; reference: our master with the native FMUs",
             "loads": "needs a conversion: the plan file (`python -m verification.interop "
                      "export c-host`)",
             "strings": ("yes: fmi2SetString / fmi2SetBoolean from the plan; read back from the "
                         "FMUs after the run: " + ", ".join(typed)),
             "order": "Gauss-Seidel by direct feedthrough, as the plan lists it: "
                      + ", ".join(order),
             "initial": "the plan's exchange after fmi2ExitInitializationMode, as ours "
                        "(Plant.u read back from the Plant before its first fmi2DoStep)"}
    plant_u0 = {k.split(".", 1)[1]: float(v[0]) for k, v in columns.items()
                if k.startswith("Plant.u.")}
    return Run(aligned(columns["time"], columns, step, lag=0, stop=stop), wall, applied,
               plant_u0, facts)


# -- the matrix --------------------------------------------------------------------------------
COLUMNS = ("engine", "loads the SSP", "applies parameter bindings",
           "sets String / Boolean parameters", "feedthrough order", "initial inputs",
           "wall time, {stop:g} s at h = {step:g} s", "max |Δ Plant.q| (m, rad)",
           "max |Δ Controller.u| (N, N·m)", "measured cause of the difference")


def _fmt(x: float) -> str:
    return "0" if x == 0 else f"{x:.2g}"


def _ratio(x: float) -> str:
    """A ratio of wall times: one decimal, two significant digits below 1."""
    return f"{x:.1f}" if x >= 0.95 else f"{x:.2g}"


class Matrix:
    """Runs the engines and computes the cells; ``rows`` holds one dict per engine."""

    def __init__(self, ssp, case: str, stop: float, step: float, short: float,
                 venv: Path = DEFAULT_VENV, log=print):
        self.ssp, self.case, self.stop, self.step, self.short = ssp, case, stop, step, short
        self.venv, self.log = Path(venv), log
        self._masters: dict = {}
        self.rows: list[dict] = []
        from spacerobot.variants import INITIAL_DEVIATION
        self.deviation = np.asarray(INITIAL_DEVIATION)

    def master(self, stop: float, step: float, applied: dict | None = None) -> Run:
        """Our master (cached by horizon, step and the applied parameters)."""
        key = (stop, step, json.dumps(applied, sort_keys=True, default=str))
        if key not in self._masters:
            run = run_master(self.ssp, self.case, stop, step, applied)
            self.log(f"  master{'' if applied is None else ' (engine parameters)'} "
                     f"{stop:g} s at h = {step:g}: {run.wall:.1f} s")
            self._masters[key] = run
        return self._masters[key]

    def add(self, name: str, engine) -> None:
        """Run ``engine(stop, step) -> Run`` at (stop, h), (short, h), (short, h/2); one row."""
        self.log(f"{name}:")
        try:
            full = engine(self.stop, self.step)
            self.log(f"  {self.stop:g} s at h = {self.step:g}: {full.wall:.1f} s")
            coarse = engine(self.short, self.step)
            fine = engine(self.short, self.step / 2)
            self.log(f"  {self.short:g} s at h and h/2: {coarse.wall:.1f} s, {fine.wall:.1f} s")
        except EngineUnavailable as exc:
            self.rows.append({"engine": name, "unavailable": str(exc)})
            self.log(f"  unavailable: {exc}")
            return
        self.rows.append(self.cells(name, full, coarse, fine))

    def cells(self, name: str, full: Run, coarse: Run, fine: Run) -> dict:
        h, ref = self.step, self.master(self.stop, self.step)
        row = {"engine": f"{name}: {full.facts.get('what', '')}", "wall": full.wall}
        row["loads"] = full.facts.get("loads", "")
        # Parameter bindings: the first common time point against our master.
        t_first, dq = first_common(full.result, ref.result, "Plant.q.", h)
        if np.max(np.abs(dq)) <= 1e-3 * np.max(np.abs(self.deviation)):
            row["bindings"] = (f"yes (Plant.q at t = {t_first:g} s = ours to "
                               f"{_fmt(np.max(np.abs(dq)))})")
        else:
            off = np.max(np.abs(dq + self.deviation))
            row["bindings"] = (f"no: Plant.q − ours at t = {t_first:g} s is "
                               f"−INITIAL_DEVIATION to {_fmt(off)}")
            if "bindings_read" in full.facts:
                row["bindings"] += (f" (fmpy's reader reads the {full.facts['bindings_read']} "
                                    "ParameterBindings; simulate_ssp never applies them)")
        row["strings"] = full.facts.get("strings", "")
        row["order"] = full.facts.get("order", "")
        # Initial inputs: the Plant's actuation in its first step against ours, u(t0).
        u_ref = {k.split(".", 1)[1]: ref.result[k][0] for k in ref.result
                 if k.startswith("Controller.u.")}
        u0 = full.plant_u0 if full.plant_u0 is not None else \
            {k.split(".", 1)[1]: full.result[k][0] for k in full.result
             if k.startswith("Controller.u.")}
        du0 = max(abs(u0[k] - u_ref[k]) for k in u_ref)
        row["initial"] = (f"Plant.u in the first step − ours u(t0): {_fmt(du0)} "
                          f"(ours: max |u(t0)| = {max(map(abs, u_ref.values())):.3g})")
        if all(v == 0 for v in u0.values()):
            row["initial"] += ": the Plant's inputs start at 0"
        if "initial" in full.facts:
            row["initial"] += f"; {full.facts['initial']}"
        if "recording" in full.facts:
            sources = difference(full.result, ref.result, "Trajectory.", h)
            row["initial"] += (f"; {full.facts['recording']} (after shifting the labels, "
                               f"Trajectory.* = ours to {_fmt(sources)})")
        row["dq"] = difference(full.result, ref.result, "Plant.q.", h)
        row["du"] = difference(full.result, ref.result, "Controller.u.", h)
        row["cause"] = self.cause(full, coarse, fine, row)
        return row

    def cause(self, full: Run, coarse: Run, fine: Run, row: dict) -> str:
        """What the unapplied parameters and what the schedule contribute, each measured."""
        h, parts = self.step, []
        if row["dq"] <= SAME and row["du"] <= SAME:
            return f"none: the same values to {_fmt(max(row['dq'], row['du']))}"
        system = _system(self.ssp, self.case)
        missing = [f"{c}.{p}" for c, comp in system.components.items() for p in comp.parameters
                   if full.applied is not None and p not in full.applied.get(c, {})]
        same_params = full.applied
        if missing:
            mine = self.master(self.stop, h, full.applied)
            ref = self.master(self.stop, h)
            pq = difference(mine.result, ref.result, "Plant.q.", h)
            pu = difference(mine.result, ref.result, "Controller.u.", h)
            what = (f"all {len(missing)} parameters" if len(missing) > 5
                    else ", ".join(missing))
            part = (f"parameters not applied ({what}): our master without them differs from "
                    f"ours by Δq {_fmt(pq)}, Δu {_fmt(pu)}")
            dev0 = np.abs(first_common(mine.result, ref.result, "Plant.q.", h)[1]
                          + self.deviation).max()
            if dev0 <= 1e-12:
                part += " (at t0: exactly −INITIAL_DEVIATION)"
            parts.append(part)
        else:
            same_params = None
        base = self.master(self.stop, h, same_params)
        sq = difference(full.result, base.result, "Plant.q.", h)
        su = difference(full.result, base.result, "Controller.u.", h)
        if sq <= SAME and su <= SAME:
            parts.append(f"schedule: none (= our master with the same parameters to "
                         f"{_fmt(max(sq, su))})")
        else:
            c = difference(coarse.result, self.master(self.short, h, same_params).result,
                           "Plant.q.", h)
            f = difference(fine.result, self.master(self.short, h / 2, same_params).result,
                           "Plant.q.", h / 2)
            ratio = c / f if f > 0 else float("inf")
            order = "first order in h" if 1.7 <= ratio <= 2.3 else "not first order"
            parts.append(f"schedule: Δq {_fmt(sq)}, Δu {_fmt(su)} against our master with the "
                         f"same parameters; {order} (Δq(h)/Δq(h/2) = {ratio:.2f} over "
                         f"{self.short:g} s)")
        return "; ".join(parts)

    def add_unavailable(self, name: str, why: str) -> None:
        self.rows.append({"engine": name, "unavailable": why})

    def markdown(self, extra: list[str]) -> str:
        head = [
            "# Interop matrix: every engine we can reach, against our master",
            "",
            "Generated by `python -m verification.interop` (`make interop`); do not edit by hand.",
            f"Case `{self.case}` of `{Path(self.ssp).name}`, {self.stop:g} s at h = "
            f"{self.step:g} s. Differences are the largest absolute difference over every "
            "coordinate (or channel) and every common communication point, against our master "
            "(`cosim.simulate`, Gauss-Seidel by feedthrough). Wall times are this run's, on a "
            "machine that may have been shared: compare them within one run only. CoFmuPy's is "
            "measured inside its venv, from the start of its coordinator to the last step; the "
            "others from the call to its return. The c-host row runs the native FMUs "
            "(build/native): its differences are against our master with the same native FMUs.",
            "",
            "| " + " | ".join(c.format(stop=self.stop, step=self.step) for c in COLUMNS) + " |",
            "|" + "---|" * len(COLUMNS),
        ]
        lines = []
        ours = self.master(self.stop, self.step).wall
        for r in self.rows:
            if "unavailable" in r:
                cells = [r["engine"]] + [r["unavailable"]] + ["—"] * (len(COLUMNS) - 2)
            else:
                wall = f"{r['wall']:.1f} s ({_ratio(r['wall'] / ours)}× ours"
                if "reference_wall" in r:
                    wall += (f"; {_ratio(r['wall'] / r['reference_wall'])}× our master with the "
                             f"native FMUs, {r['reference_wall']:.1f} s")
                if "wall_note" in r:
                    wall += f"; {r['wall_note']}"
                cells = [r["engine"], r["loads"], r["bindings"], r["strings"], r["order"],
                         r["initial"], wall + ")",
                         _fmt(r["dq"]), _fmt(r["du"]),
                         r["cause"]]
            lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
        return "\n".join(head + lines + [""] + extra + [""] + USAGE) + "\n"


#: Fixed prose under the matrix: how to run each engine as it was run here (no numbers).
USAGE = """## Running the SSP in each engine, as the matrix did

- **fmpy**: `fmpy.ssp.simulate_ssp` reads only `SystemStructure.ssd` and never applies its
  ParameterBindings. Pass the bindings yourself:
  `simulate_ssp(ssp, stop_time=T, step_size=h, parameter_set=verification.interop.fmpy_parameter_set(cosim.read_system_description(ssp, case)))`
  (names `Component.variable`, Booleans as Python bools). fmpy cannot set a String: run the
  call inside `verification.interop.fmpy_spies(set_strings=True)`, which lends
  `fmpy.ssp.simulation.set_value` an fmi2SetString branch for the call. Its rows labelled t
  hold the values after the step to t + h, and it starts every input at 0.
- **CoFmuPy**: `python -m verification.interop export cofmupy --case C --out DIR` writes
  `DIR/C.json` (FMUs, connections, Real parameters and the initial inputs) for
  `cofmupy.Coordinator().start("DIR/C.json")`, and `DIR/C.api.json` with what the JSON cannot
  hold. The workaround that was run (`verification/export_cofmupy.py`, `--api`): build the
  coordinator's parts as `Coordinator.start` does, set the String and Boolean parameters with
  fmpy's `setString` / `setBoolean` on each handler's FMU after `DefaultMaster(...)` and before
  `init_simulation`, and pass our feedthrough order as `sequence_order`. CoFmuPy needs its own
  venv: `python -m verification.interop setup-cofmupy` (pip from PyPI: `cofmupy`, and `pin`
  for the Plant FMU).
- **libcosim**: `libcosimpy.CosimExecution.from_ssp_file("<variant>.ssd")` on the extracted
  SSP (`verification.libcosim_run.run_libcosim`).
- **C host** (`make c-host native`): `python -m verification.interop export c-host --ssp
  build/native/SpaceRobot.ssp --case C --out DIR` writes `DIR/C.plan` (the FMUs in our
  feedthrough order, every parameter-set value as a typed start value, our Gauss-Seidel
  exchange as get/set lines) and the FMUs beside it; then
  `env -i build/hosts/fmi2host --system DIR/C.plan --output-file C.csv` runs them with no
  Python anywhere (the plan's format: tests/hosts/fmi2host.c, "system mode").
""".splitlines()


def build(ssp, case: str, stop: float, step: float, short: float, venv: Path,
          log=print, native_ssp: Path = DEFAULT_NATIVE_SSP,
          host: Path = DEFAULT_HOST) -> tuple[Matrix, list[str]]:
    """Run every engine; the matrix and the notes under it (each computed here). The c-host
    row runs ``native_ssp`` in ``host`` and compares it with our master on ``native_ssp``."""
    m = Matrix(ssp, case, stop, step, short, venv, log)
    notes = []

    m.add("master", m.master)
    m.add("jacobi", lambda s, h: run_jacobi(ssp, case, s, h))
    m.add("libcosim", lambda s, h: run_libcosim(ssp, case, s, h))
    if m.rows[-1].get("cause") and "unavailable" not in m.rows[-1]:
        lc, jac = run_libcosim(ssp, case, short, step), run_jacobi(ssp, case, short, step)
        same = max(difference(lc.result, jac.result, p, step) for _, p, _ in COMPARED)
        notes.append(f"- libcosim against our Jacobi run ({short:g} s at h): largest difference "
                     f"{_fmt(same)}: its difference to our master is the Jacobi schedule.")
    m.add("fmpy", lambda s, h: run_fmpy(ssp, case, s, h, with_parameter_set=False))
    m.add("fmpy+set", lambda s, h: run_fmpy(ssp, case, s, h, with_parameter_set=True))
    if "cause" in m.rows[-1]:
        fed = run_fmpy(ssp, case, short, step, with_parameter_set=True, initial_inputs=True)
        jac = run_jacobi(ssp, case, short, step)
        m.rows[-1]["cause"] += (
            f"; given our inputs at t0 in its first step (a spy on fmpy's do_step), it is our "
            f"Jacobi run to Δq {_fmt(difference(fed.result, jac.result, 'Plant.q.', step))}, "
            f"Δu {_fmt(difference(fed.result, jac.result, 'Controller.u.', step))} "
            f"({short:g} s): the rest is the Jacobi schedule and the inputs at 0")
    work = Path(tempfile.mkdtemp(prefix="interop_cofmupy_"))
    try:
        python = cofmupy_python(venv)
        from verification.export_cofmupy import export
        config = export(ssp, case, work, stop)
        typed = json.loads(_cofmupy(python, "probe", config))
        strings = "; ".join(f"{k} ({kind}) in the JSON: {msg}" for k, (kind, msg) in typed.items())
        orders = cofmupy_orders(python, config)
        loop = {tuple(g) for o in orders.values() for g in o if len(g) > 1}
        first = {s: next(g for g in o if len(g) > 1)[0] for s, o in orders.items()}
        order_cell = (f"strongly connected components; the loop "
                      f"{' / '.join(sorted(', '.join(g) for g in loop))} in a set's order: "
                      f"Plant first for PYTHONHASHSEED in "
                      f"{{{', '.join(s for s, f in first.items() if f == 'Plant')}}} of 0-7 "
                      f"(this run: 0)")

        def json_run(s, h):
            r = run_cofmupy(ssp, case, s, h, venv, use_api=False)
            r.facts.update(strings=strings + " — left out (start values stay)", order=order_cell
                           + f"; gauss_seidel: {r.facts['sequence']}")
            return r

        def api_run(s, h):
            r = run_cofmupy(ssp, case, s, h, venv, use_api=True)
            r.facts.update(strings="set with fmpy setString / setBoolean on each handler's FMU "
                                   "between fmi2Instantiate and fmi2SetupExperiment",
                           order=f"given through the API: {r.facts['sequence']}")
            return r

        m.add("cofmupy", json_run)
        m.add("cofmupy+api", api_run)
        if "cause" in m.rows[-1]:
            m.rows[-1]["cause"] += "; " + integral_off(ssp, case, short, step, venv)
        other = next((k for k, f in first.items() if f != "Plant"), None)
        if other is not None:
            alt = run_cofmupy(ssp, case, short, step, venv, use_api=False, seed=other)
            same = run_cofmupy(ssp, case, short, step, venv, use_api=False)
            base = m.master(short, step, same.applied)
            d_alt = difference(alt.result, base.result, "Plant.q.", step)
            d_same = difference(same.result, base.result, "Plant.q.", step)
            notes.append(f"- CoFmuPy from the JSON with PYTHONHASHSEED={other} (loop order "
                         f"{alt.facts['sequence']}): Δq {_fmt(d_alt)} against our master with "
                         f"the same parameters over {short:g} s, Δq {_fmt(d_same)} with "
                         f"PYTHONHASHSEED=0 ({same.facts['sequence']}).")
        probe = run_cofmupy(ssp, case, step * 2, step, venv, use_api=True)
        loaded = Path(probe.facts["pythonfmu"] or "?")
        bundled = "resources" in loaded.parts
        notes.append(f"- In CoFmuPy's venv the FMUs imported pythonfmu from "
                     f"`{'/'.join(loaded.parts[-3:])}`: "
                     + ("the copy bundled in the FMU, not the venv's." if bundled
                        else "the venv's own."))
    except EngineUnavailable as exc:
        m.add_unavailable("cofmupy", str(exc))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    add_c_host(m, notes, native_ssp, host)
    return m, notes


def add_c_host(m: Matrix, notes: list[str], native_ssp: Path, host: Path) -> None:
    """The c-host row of ``m`` (the native FMUs in ``host``, against our master with them)
    and its note, or the row saying what is not built."""
    missing = c_host(host, native_ssp)
    if missing:
        m.add_unavailable("c-host", "not built here: " + missing)
        return
    case, stop, step = m.case, m.stop, m.step
    native = Matrix(native_ssp, case, stop, step, m.short, m.venv, m.log)
    runs: list[Run] = []

    def engine(s, h):
        try:
            runs.append(run_c_host(native_ssp, case, s, h, host))
        except RuntimeError as exc:  # the host's own report is the row
            raise EngineUnavailable(str(exc)) from None
        return runs[-1]
    native.add("c-host", engine)
    row = native.rows[-1]
    m.rows.append(row)
    if "cause" not in row:
        return
    ref = native.master(stop, step)
    row["reference_wall"] = ref.wall
    lean = run_c_host(native_ssp, case, stop, step, host, record=["Plant.q.x"])
    row["wall_note"] = (f"recording 1 column instead of {len(runs[0].result) - 1} "
                        f"(%.17g text): {lean.wall:.1f} s")
    if row["cause"].startswith("none"):
        keys = [k for k in ref.result if k != "time"]
        same = all(np.array_equal(runs[0].result[k], ref.result[k]) for k in keys)
        row["cause"] = (f"none: bit for bit against our master with the native FMUs, in all "
                        f"{len(keys)} recorded outputs at all {len(ref.result['time'])} points: "
                        "the plan's schedule and initialization are ours" if same else
                        row["cause"] + " (to rounding, not bit for bit)")
    pyfmu = m.master(stop, step)
    notes.append(f"- The native FMUs against the pythonfmu FMUs, both in our master ({stop:g} s "
                 f"at h): Δq {_fmt(difference(ref.result, pyfmu.result, 'Plant.q.', step))}, Δu "
                 f"{_fmt(difference(ref.result, pyfmu.result, 'Controller.u.', step))}; our master "
                 f"with the native FMUs took {ref.wall:.1f} s.")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["setup-cofmupy"]:
        try:
            print(ensure_cofmupy_venv(Path(argv[1]) if len(argv) > 1 else DEFAULT_VENV))
        except EngineUnavailable as exc:
            print(exc, file=sys.stderr)
            return 1
        return 0
    if argv[:2] == ["export", "cofmupy"]:
        p = argparse.ArgumentParser(prog="python -m verification.interop export cofmupy",
                                    description="write a CoFmuPy configuration of one variant")
        p.add_argument("--ssp", type=Path, default=DEFAULT_SSP)
        p.add_argument("--case", default="fsmc-nominal")
        p.add_argument("--stop", type=float, default=20.0, help="stop time for the FMUs (s)")
        p.add_argument("--out", type=Path, default=ROOT / "build" / "cofmupy")
        a = p.parse_args(argv[2:])
        if not a.ssp.is_file():
            print(f"{a.ssp} not found: run `python build_fmus.py` first", file=sys.stderr)
            return 2
        from verification.export_cofmupy import export
        print(export(a.ssp, a.case, a.out, a.stop))
        return 0
    if argv[:2] == ["export", "c-host"]:
        p = argparse.ArgumentParser(prog="python -m verification.interop export c-host",
                                    description="write a plan of one variant for "
                                                "`fmi2host --system` (and its FMUs beside it)")
        p.add_argument("--ssp", type=Path, default=DEFAULT_NATIVE_SSP)
        p.add_argument("--case", default="fsmc-nominal")
        p.add_argument("--stop", type=float, default=20.0, help="stop time (s)")
        p.add_argument("--step", type=float, default=1e-3, help="communication step h (s)")
        p.add_argument("--out", type=Path, default=ROOT / "build" / "c-host")
        a = p.parse_args(argv[2:])
        if not a.ssp.is_file():
            print(f"{a.ssp} not found: run `make native` first", file=sys.stderr)
            return 2
        from verification.export_chost import export
        print(export(a.ssp, a.case, a.out, a.stop, a.step))
        return 0
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ssp", type=Path, default=DEFAULT_SSP)
    p.add_argument("--case", default="fsmc-nominal")
    p.add_argument("--stop", type=float, default=20.0, help="horizon of the matrix (s)")
    p.add_argument("--step", type=float, default=1e-3, help="communication step h (s)")
    p.add_argument("--short", type=float, default=2.0,
                   help="horizon of the h vs h/2 runs that measure the order (s)")
    p.add_argument("--cofmupy-venv", type=Path, default=DEFAULT_VENV)
    p.add_argument("--native-ssp", type=Path, default=DEFAULT_NATIVE_SSP,
                   help="the native FMUs' SSP, for the c-host row (make native)")
    p.add_argument("--host", type=Path, default=DEFAULT_HOST,
                   help="fmi2host with its system mode, for the c-host row (make c-host)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    a = p.parse_args(argv)
    if not a.ssp.is_file():
        print(f"{a.ssp} not found: run `python build_fmus.py` first", file=sys.stderr)
        return 2
    matrix, notes = build(a.ssp, a.case, a.stop, a.step, a.short, a.cofmupy_venv,
                          native_ssp=a.native_ssp, host=a.host)
    text = matrix.markdown(notes)
    from cosim.recorder import atomic_write_text
    a.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(a.out, text)
    print(text)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
