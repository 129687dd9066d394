"""The FMUs on a clean host: a fresh virtual environment with only numpy and pin (+ fmpy).

pythonfmu FMUs run their Python code in the importing process's interpreter (or one they start);
pythonfmu itself and our packages ship inside each FMU's resources. This test proves that
nothing else is needed: it creates a venv in a temporary folder, installs numpy and pin (the
versions of this project's venv) and fmpy as the driver, and runs every FMU's cross-check
experiment there in a subprocess (isolated mode, outside the repository). The results must equal
the same experiments run here, and the modules the FMUs import must come from the standard
library, the FMU's own resources, or the numpy / pin distributions.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from verification import crosscheck

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

DRIVER = textwrap.dedent(r'''
    import importlib.util, json, sys, sysconfig
    spec = json.load(open(sys.argv[1]))
    # Nothing of the project nor pythonfmu is installed in this interpreter.
    absent = [m for m in ("pythonfmu", "spacerobot", "cosim", "fmus", "scipy")
              if importlib.util.find_spec(m) is not None]
    import fmpy.fmi2, fmpy.simulation
    from fmpy import read_model_description, simulate_fmu
    from fmpy.util import read_csv
    for exp in spec["experiments"].values():  # fmpy's own lazy imports happen here
        read_model_description(exp["fmu"])
    before = set(sys.modules)
    results = {}
    for model, exp in spec["experiments"].items():
        r = simulate_fmu(exp["fmu"], start_time=exp["start"], stop_time=exp["stop"],
                         step_size=exp["step"], output_interval=exp["step"],
                         relative_tolerance=exp["rel_tol"],
                         input=read_csv(exp["input"]) if exp["input"] else None,
                         output=exp["outputs"])
        results[model] = {n: r[n].tolist() for n in r.dtype.names}
    loaded = {}
    for name in sorted(set(sys.modules) - before):
        top = name.split(".")[0]
        mod = sys.modules.get(top)
        loaded[top] = getattr(mod, "__file__", None) or "(built-in)"
    json.dump({"absent_violations": absent, "results": results, "loaded": loaded,
               "purelib": sysconfig.get_paths()["purelib"], "stdlib": sysconfig.get_paths()["stdlib"],
               "executable": sys.executable}, open(sys.argv[2], "w"))
''')


def _run(cmd, timeout, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


def test_fmus_run_in_a_fresh_venv_with_only_numpy_and_pin(fmu_dir, tmp_path):
    start = time.monotonic()
    venv = tmp_path / "host"
    made = _run([sys.executable, "-m", "venv", str(venv)], 60)
    assert made.returncode == 0, made.stderr
    python = venv / "bin" / "python"
    pins = [f"{d}=={metadata.version(d)}" for d in ("numpy", "pin", "fmpy")]
    try:
        pip = _run([str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                    *pins], 240)
    except subprocess.TimeoutExpired:
        pytest.skip(f"pip install {' '.join(pins)} timed out (offline?)")
    if pip.returncode != 0:
        pytest.skip(f"pip install {' '.join(pins)} failed (offline?): {pip.stderr[-500:]}")
    installed = time.monotonic() - start

    experiments, ours = {}, {}
    for model, exp in crosscheck.EXPERIMENTS.items():
        fmu = fmu_dir / f"{model}.fmu"
        inp = exp.path("in.csv") if exp.inputs is not None else None
        experiments[model] = {"fmu": str(fmu), "start": exp.start, "stop": exp.stop,
                              "step": exp.step, "rel_tol": exp.rel_tol,
                              "input": None if inp is None else str(inp),
                              "outputs": list(exp.outputs)}
        ours[model] = crosscheck.simulate(exp, fmu, inp)
    spec, out = tmp_path / "spec.json", tmp_path / "out.json"
    spec.write_text(json.dumps({"experiments": experiments}))
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)}
    run = _run([str(python), "-I", str(driver), str(spec), str(out)], 120, cwd=tmp_path, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(out.read_text())
    assert got["absent_violations"] == []
    assert Path(got["executable"]).parent == venv / "bin"

    for model, exp in crosscheck.EXPERIMENTS.items():
        for name in ("time", *exp.outputs):
            y = np.array(got["results"][model][name])
            assert np.all(np.isfinite(y)), (model, name)
            # Same FMU, same numpy/pin/fmpy versions, same machine: the same bits are expected;
            # crosscheck.TOL leaves room for a differently built wheel.
            ref = ours[model][name]
            assert np.max(np.abs(y - ref)) <= crosscheck.TOL * max(1.0, np.max(np.abs(ref))), \
                (model, name)

    # What the FMUs imported beyond fmpy: the stdlib, their own resources, numpy and pin.
    allowed = set()
    for dist in ("numpy", "pin"):
        allowed |= {str(f).split("/")[0] for f in metadata.distribution(dist).files or []}
        for req in metadata.requires(dist) or []:  # pin's own dependencies (cmeel, coal, ...)
            name = req.split(";")[0].split()[0].split("<")[0].split(">")[0].split("=")[0]
            try:
                allowed |= {str(f).split("/")[0] for f in metadata.distribution(name).files or []}
            except metadata.PackageNotFoundError:
                pass
    foreign = {}
    for top, where in got["loaded"].items():
        if where == "(built-in)" or where.startswith(got["stdlib"]) or "/resources/" in where:
            continue
        rel = where[len(got["purelib"]) + 1:] if where.startswith(got["purelib"]) else where
        if rel.split("/")[0] not in allowed:
            foreign[top] = where
    assert foreign == {}, foreign
    elapsed = time.monotonic() - start
    print(f"\nclean host: venv + pip {installed:.1f} s, total {elapsed:.1f} s; FMU imports: "
          + ", ".join(sorted(t for t, w in got["loaded"].items() if "/resources/" in w
                             or w.startswith(got["purelib"]))))
