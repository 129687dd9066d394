"""The paper's closed loop rebuilt from independent parts, against the monolithic loop and the
co-simulated system.

The independent loop (``independent_loop``) orders a communication step as the docs say
(docs/conventions.md, spacerobot/simulation.py): at t_n the closed-form quintic, the paper's
disturbance, the paper's law on the controller's model (verification/references.py, H and C qd
from the oracle), then the plant (the oracle's equations, DOP853 at 1e-12) over [t_n, t_n + h]
with u + d held, and the error integral by forward Euler. Nothing of it calls the code under
test; the initial state is the case's (an input of the experiment, not a result).

* The monolithic loop (spacerobot.simulation) of the parametric case (plant changed, the
  controller keeping the nominal model) and of the disturbed SMC case equals it.
* The co-simulated system with the Controller's model.* set to the changed plant (model =
  plant) equals the independent loop with that model, and differs from the parametric case:
  a Controller that ignores model.* would reproduce the parametric case instead.

Tolerance 1e-11 relative to each signal's largest value (or 1): per step, RK4 at 1 ms against
DOP853 differs by ~1e-15 and the stable loop does not amplify it over these 50 ms (measured
over 0.3 s: q <= 3.3e-16, u <= 2.1e-15, s <= 1.1e-15, the co-simulation the same); the model
mismatch of the parametric case moves u by 7.5e-2. 50 ms keeps the test a few seconds, as the
mutation kill set needs (docs/testing.md).
"""
from __future__ import annotations

import numpy as np
import pytest

from spacerobot import variants
from spacerobot.simulation import simulate
from verification import lagrangian_oracle as oracle
from verification import references

STOP, STEP = 0.05, 1e-3
TOL = 1e-11


def independent_loop(plant, model, q0, qd0, mode, disturbed, stop=STOP, step=STEP) -> dict:
    """(N + 1, 9) arrays q, qd, q_des, qd_des, qdd_des, u, d, s and (N + 1, 3) ee of the loop
    described in the module docstring (the monolithic loop's keys)."""
    n_steps = int(round(stop / step))
    x = np.concatenate((q0, qd0)).astype(float)
    e_int = np.zeros(9)
    out = {k: np.empty((n_steps + 1, 9)) for k in ("q", "qd", "q_des", "qd_des", "qdd_des", "u",
                                                  "d", "s")}
    out["ee"] = np.empty((n_steps + 1, 3))
    for n in range(n_steps + 1):
        t = n * step
        q, qd = x[:9], x[9:]
        q_des, qd_des, qdd_des = references.quintic(t, references.PAPER_START,
                                                    references.PAPER_END)
        d = references.paper_disturbance(t) if disturbed else np.zeros(9)
        u, s = references.control_law(model, q, qd, q_des, qd_des, qdd_des, e_int, mode=mode)
        for key, value in (("q", q), ("qd", qd), ("q_des", q_des), ("qd_des", qd_des),
                           ("qdd_des", qdd_des), ("u", u), ("d", d), ("s", s),
                           ("ee", oracle.end_effector(plant, q))):
            out[key][n] = value
        if n == n_steps:
            break
        x = oracle.simulate_held(plant, x, [t, t + step], [u + d])[-1]
        e_int = e_int + step * (q_des - q)
    return out


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


NOMINAL = oracle.load()
CHANGED = oracle.parametric_change(NOMINAL)


@pytest.mark.parametrize("case, plant, model, mode, disturbed", [
    ("fsmc-parametric", CHANGED, NOMINAL, "FSMC", False),
    ("smc-disturbance", NOMINAL, NOMINAL, "SMC", True),
])
def test_monolithic_loop_equals_the_independent_loop(case, plant, model, mode, disturbed):
    sc = variants.closed_loop(case)
    ref = independent_loop(plant, model, sc.plant.q0, sc.plant.qd0, mode, disturbed)
    run = simulate(sc, stop=STOP, step=STEP)
    assert set(run) == set(ref) | {"time"}
    for key, value in ref.items():
        assert run[key].shape == value.shape, key
        assert _rel(run[key], value) <= TOL, (case, key, _rel(run[key], value))
    # the case starts the plant at the paper's start plus the documented initial deviation
    np.testing.assert_array_equal(sc.plant.q0, references.PAPER_START
                                  + variants.INITIAL_DEVIATION)


@pytest.mark.fmu
def test_controller_model_parameters_reach_the_cosimulated_law(ssp):
    from cosim import CoSimulation, MemoryRecorder
    from cosim.ssd import read_system_description, with_parameters
    coords = ("x", "y", "z", "phi", "theta", "psi", "th1", "th2", "th3")
    channels = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z",
                "tau1", "tau2", "tau3")
    system = read_system_description(ssp, "fsmc-parametric")
    overrides = {f"Controller.{k}": v for k, v in oracle.to_parameters(CHANGED, "model.").items()}
    runs = {}
    for label, sys_ in (("model = plant", with_parameters(system, overrides)),
                        ("parametric case", system)):
        r = CoSimulation(sys_).run(stop=STOP, recorder=MemoryRecorder()).result()
        runs[label] = {"q": np.column_stack([r[f"Plant.q.{c}"] for c in coords]),
                       "u": np.column_stack([r[f"Controller.u.{c}"] for c in channels])}
    q0 = runs["model = plant"]["q"][0]
    ref = independent_loop(CHANGED, CHANGED, q0, np.zeros(9), "FSMC", False)
    for key in ("q", "u"):
        assert _rel(runs["model = plant"][key], ref[key]) <= TOL, key
    # ... and that is not the parametric case: the model matters by far more than TOL
    assert _rel(runs["parametric case"]["u"], ref["u"]) > 1e-3


def test_monolithic_loop_time_grid_default_step_and_late_start():
    """The default communication step is 1 ms and a run may start later than 0: the grid is
    start + n step and the reference is evaluated there (the quintic at t = 0.5 s)."""
    sc = variants.closed_loop("fsmc-nominal")
    run = simulate(sc, stop=0.01)
    np.testing.assert_allclose(run["time"], np.arange(11) * 1e-3, rtol=0, atol=1e-15)
    late = simulate(sc, stop=0.51, start=0.5)
    np.testing.assert_allclose(late["time"], 0.5 + np.arange(11) * 1e-3, rtol=0, atol=1e-15)
    expected = references.quintic(0.5, references.PAPER_START, references.PAPER_END)[0]
    np.testing.assert_allclose(late["q_des"][0], expected, rtol=0, atol=1e-15)
