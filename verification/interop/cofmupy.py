"""CoFmuPy as an engine of the matrix, in its own venv (``venv``): the case exported as CoFmuPy's
JSON (``verification.export_cofmupy``), run as documented (``Coordinator().start(json)``) or
with the API workaround for what the JSON cannot express."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .master import run_master
from .runs import ROOT, Run, aligned, case_system, difference, fmt
from .venv import cofmupy_python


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
    or with the API workaround; ``overrides`` as in ``runs.case_system``."""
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
    system = case_system(ssp, case, overrides=overrides)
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
    return (f"with Controller.Ki.* = 1e-9 in both runs ({stop:g} s): Δq {fmt(dq)}, Δu "
            f"{fmt(du)}, so the rest is the Controller's error integral, which CoFmuPy "
            "advances with the inputs of the step's end (it sets the inputs, then steps)")
