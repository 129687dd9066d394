"""Independent expected values for the committed cross-check references.

tests/test_crosscheck.py shows that the FMUs reproduce fmus/<block>/crosscheck/<Model>_ref.csv;
but those files are what the FMUs wrote, so regenerating them after a change would hide a bug.
Here each reference is recomputed from a second formulation that shares no code with the FMUs
(verification/lagrangian_oracle.py, verification/references.py), on the committed input file
and options, and compared at a stated tolerance:

* Plant: the oracle's equations of motion (robot.toml read by the oracle) integrated by scipy's
  DOP853 (rtol = atol = 1e-12) with the inputs held per communication step, from the paper's
  initial state; outputs q, qd, ee, momentum and kinetic energy by the oracle's kinematics.
* Controller: Eq. 20-26 with the oracle's H and C qd, the paper's gains and fuzzy map, the
  error integral advanced by forward Euler per step, and fmpy's recording order (a row t_n+1
  holds the output of the inputs of t_n with the integral of t_n+1, verification/crosscheck.py).
* Trajectory: the closed-form quintic from the paper's start and end over 0..20 s.
* Disturbance: Section 5's sinusoids with Eq. 19's sign.
"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy.util import read_csv

from verification import crosscheck
from verification import lagrangian_oracle as oracle
from verification import references

COORDS = ("x", "y", "z", "phi", "theta", "psi", "th1", "th2", "th3")
CHANNELS = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z",
            "tau1", "tau2", "tau3")


def _files(model):
    exp = crosscheck.EXPERIMENTS[model]
    ref = read_csv(str(exp.path("ref.csv")))
    inp = read_csv(str(exp.path("in.csv"))) if exp.path("in.csv").exists() else None
    opt = crosscheck.read_opt(exp.path("ref.opt"))
    return exp, ref, inp, opt


def _assert_close(expected: dict, ref, tol: float) -> dict:
    """Per signal max |ref - expected| / max(1, max |expected|) <= tol; returns the errors."""
    errors = {}
    for name, values in expected.items():
        errors[name] = float(np.max(np.abs(ref[name] - values))
                             / max(1.0, float(np.max(np.abs(values)))))
    assert max(errors.values()) <= tol, errors
    return errors


def test_trajectory_reference_is_the_closed_form_quintic():
    """Tolerance 1e-14: the same polynomial evaluated in another order (measured 2.1e-16)."""
    exp, ref, _, _ = _files("Trajectory")
    rows = [references.quintic(t, references.PAPER_START, references.PAPER_END)
            for t in ref["time"]]
    expected = {}
    for name in exp.outputs:
        group, coord = name.split(".")
        which = ("q_des", "qd_des", "qdd_des").index(group)
        expected[name] = np.array([r[which][COORDS.index(coord)] for r in rows])
    print("Trajectory:", max(_assert_close(expected, ref, 1e-14).values()))


def test_disturbance_reference_is_the_papers_sinusoids_with_eq19_sign():
    """Tolerance 1e-15 (absolute on values <= 0.4): the same sines (measured 8.3e-17)."""
    exp, ref, _, _ = _files("Disturbance")
    d = np.array([references.paper_disturbance(t) for t in ref["time"]])
    expected = {name: d[:, CHANNELS.index(name.split(".")[1])] for name in exp.outputs}
    print("Disturbance:", max(_assert_close(expected, ref, 1e-15).values()))


def test_controller_reference_is_the_papers_law_with_the_oracle_model():
    """Tolerance 1e-12 relative: pinocchio's RNEA against the oracle's sums, exact to
    rounding (measured 4.6e-15); the error integral is the same forward-Euler sum."""
    exp, ref, inp, opt = _files("Controller")
    model = oracle.load()
    group = {g: np.column_stack([inp[f"{g}.{c}"] for c in COORDS])
             for g in ("q", "qd", "q_des", "qd_des", "qdd_des")}
    h = opt["StepSize"]
    e_int = np.zeros(9)
    rows = []
    for k in range(len(ref)):
        j = max(k - 1, 0)                  # fmpy records row k after the step from row k - 1
        if k > 0:
            e_int = e_int + h * (group["q_des"][k - 1] - group["q"][k - 1])
        u, s = references.control_law(model, *(group[g][j] for g in group), e_int)
        rows.append(np.concatenate((u, s)))
    rows = np.array(rows)
    names = [f"u.{c}" for c in CHANNELS] + [f"s.{c}" for c in COORDS]
    expected = {n: rows[:, names.index(n)] for n in exp.outputs}
    print("Controller:", max(_assert_close(expected, ref, 1e-12).values()))


@pytest.mark.slow
def test_plant_reference_is_the_oracle_integrated_by_scipy():
    """The committed Plant reference (RK4 at 1 ms in the FMU) against the oracle integrated by
    DOP853 at 1e-12 through the same held inputs, 3 s. Tolerance 1e-11 relative to each
    signal's largest value (or 1): the difference is RK4's global error plus DOP853's, measured
    3.0e-15 (momentum.x); 1e-11 leaves room for another libm or BLAS over 3000 steps, while a
    wrong sign of d, a swapped inertia or a missing Coriolis term gives >= 1e-5."""
    exp, ref, inp, opt = _files("Plant")
    robot = oracle.load()
    times = inp["time"]
    u = np.column_stack([inp[f"u.{c}"] + inp[f"d.{c}"] for c in CHANNELS])
    x0 = np.concatenate((references.PAPER_START, np.zeros(9)))
    xs = oracle.simulate_held(robot, x0, times, u)
    np.testing.assert_allclose(times, ref["time"], rtol=0, atol=1e-12)
    expected = {}
    for name in exp.outputs:
        group, _, what = name.partition(".")
        if group in ("q", "qd"):
            expected[name] = xs[:, (0 if group == "q" else 9) + COORDS.index(what)]
        elif group == "ee":
            expected[name] = np.array([oracle.end_effector(robot, x[:9])[0] for x in xs])
        elif group == "momentum":
            expected[name] = np.array([oracle.momenta(robot, x[:9], x[9:])[0][0] for x in xs])
        elif name == "kinetic_energy":
            expected[name] = np.array([oracle.kinetic_energy(robot, x[:9], x[9:]) for x in xs])
        else:
            raise AssertionError(f"no independent formula for the output {name}")
    errors = _assert_close(expected, ref, 1e-11)
    print("Plant reference vs oracle + DOP853:", max(errors.items(), key=lambda kv: kv[1]))
