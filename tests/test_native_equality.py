"""The native FMUs compute what their pythonfmu twins compute.

1. Each FMU alone on its cross-check input (fmus/<block>/crosscheck/, driven with fmpy exactly
   as tests/test_crosscheck.py does): native against twin, and native against the committed
   reference within the cross-check's tolerance.
2. The six closed-loop cases of SpaceRobot.ssp through our master for 30 s: the largest
   |native - twin| of every output group, and the ITAE of the tracking error.

Both are ports in the same floating-point order (docs/fmus.md, "The native FMUs"): on this
machine the differences are exactly zero. The asserted bounds leave room for another libm or
compiler (FSMC: 1e-9 on the states, 1e-9 relative on ITAE). SMC's sgn(s) switches on the sign of
a sliding surface that is ~0 once sliding: a difference of one rounding unit in s can flip a
switching decision and change u by the full switching amplitude G * H (tens of N) for one step,
so for SMC only the states are bounded (1e-6), and u and s are reported, not bounded.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pytest
from fmpy.util import read_csv

import cosim
from campaigns import metrics
from study.measures import tracking_error
from verification import crosscheck
from native_helpers import MODELS, native_dir  # noqa: F401

pytestmark = pytest.mark.fmu
from spacerobot.variants import PAPER_VARIANTS  # noqa: E402
STOP = 30.0


@pytest.mark.parametrize("model", MODELS)
def test_crosscheck_native_equals_twin(fmu_dir, native_dir, model):  # noqa: F811
    exp = crosscheck.EXPERIMENTS[model]
    opt = crosscheck.read_opt(exp.path("ref.opt"))
    inp = exp.path("in.csv") if exp.inputs is not None else None
    python = crosscheck.simulate(exp, fmu_dir / f"{model}.fmu", inp, opt)
    native = crosscheck.simulate(exp, native_dir / f"{model}.fmu", inp, opt)
    diff = crosscheck.max_relative_difference(native, python)
    assert max(diff.values()) <= 1e-12, diff  # measured: 0.0 for all four
    ref = read_csv(str(exp.path("ref.csv")))
    assert max(crosscheck.max_relative_difference(native, ref).values()) <= crosscheck.TOL


def groups(a: dict, b: dict) -> dict[str, float]:
    """Largest |a - b| per output group (``Component.group``) over the whole run."""
    out: dict[str, float] = {}
    for key in a:
        if key == "time":
            continue
        group = key.rsplit(".", 1)[0] if key.count(".") > 1 else key
        out[group] = max(out.get(group, 0.0), float(np.max(np.abs(a[key] - b[key]))))
    return out


def itae(r: dict) -> np.ndarray:
    return metrics.itae(r["time"], tracking_error(r))


@pytest.fixture(scope="module")
def closed_loops(fmu_dir, native_dir):  # noqa: F811
    out = {}
    for case in PAPER_VARIANTS:
        python = cosim.simulate(fmu_dir / "SpaceRobot.ssp", variant=case, stop=STOP)
        native = cosim.simulate(native_dir / "SpaceRobot.ssp", variant=case, stop=STOP)
        assert np.array_equal(python["time"], native["time"])
        rel = np.abs(itae(native) / itae(python) - 1)
        out[case] = {"groups": groups(native, python), "itae_rel": float(rel.max())}
    report = os.environ.get("NATIVE_EQUALITY_REPORT")
    if report:  # the numbers of docs/fmus.md
        with open(report, "w") as f:
            json.dump(out, f, indent=1)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("case", PAPER_VARIANTS)
def test_closed_loop_native_equals_twin(closed_loops, case):
    r = closed_loops[case]
    states = max(v for g, v in r["groups"].items() if g in ("Plant.q", "Plant.qd"))
    if case.startswith("fsmc"):
        assert states <= 1e-9, r
        assert r["itae_rel"] <= 1e-9, r
        assert max(r["groups"].values()) <= 1e-9, r
    else:
        assert states <= 1e-6, r
        assert r["itae_rel"] <= 1e-6, r


#: Controller modes beyond the paper: (mode, relative bound on the states, on u). BLSMC, NFSMC
#: and STSMC are the same operations in the same order as the twin (measured 0). FREE solves
#: H_bb x = b with Eigen's partial-pivot LU where the twin calls LAPACK's (numpy.linalg.solve)
#: and forms H_bm qdd_m with Eigen instead of BLAS: a rounding unit of difference per step,
#: measured 7e-16 relative on u and 2e-15 on the states over 2 s; bounded by 1e-12 (the
#: rounding grows with the run; 1e-12 leaves three decades for another libm or LAPACK).
MODES_BEYOND = [("BLSMC", 0.0, 0.0), ("NFSMC", 0.0, 0.0), ("STSMC", 0.0, 0.0),
                ("FREE", 1e-12, 1e-12)]


@pytest.mark.parametrize("mode, state_bound, u_bound", MODES_BEYOND, ids=[m[0] for m in MODES_BEYOND])
def test_native_controller_equals_twin_in_every_mode(fmu_dir, native_dir, mode, state_bound,  # noqa: F811
                                                     u_bound):
    """2 s of fsmc-nominal with Controller.mode set: native against twin through our master."""
    runs = [cosim.simulate(folder / "SpaceRobot.ssp", variant="fsmc-nominal", stop=2.0,
                           parameters={"Controller.mode": mode}) for folder in (fmu_dir, native_dir)]
    python, native = runs
    for key in python:
        if key == "time":
            continue
        a, b = np.asarray(python[key]), np.asarray(native[key])
        scale = max(float(np.max(np.abs(a))), 1.0)
        bound = u_bound if key.startswith("Controller.u.") else state_bound
        assert float(np.max(np.abs(a - b))) <= bound * scale, (key, float(np.max(np.abs(a - b))))
