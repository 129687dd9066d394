"""Every engine of the interop matrix (verification/interop/) against our master.

Each test compares an engine with our master at the tolerance its measured cause explains:
- ignored ParameterBindings (fmpy.simulate_ssp as a user calls it): at the first recorded
  point (t = h) the plant is off by exactly the fitted INITIAL_DEVIATION, up to one step of
  motion (measured 3.4e-7 at h = 1 ms; bound 1e-5);
- a one-step delay of a Jacobi schedule, or CoFmuPy's: the difference is first order, so it
  halves with h (observed ratios 1.99-2.01; [1.8, 2.2] leaves room for the second-order rest);
  and once the cause is removed (fmpy given our initial inputs = our Jacobi run; CoFmuPy with
  the error integral made negligible = our master), what is left is rounding.
Horizons are short (0.5 s); the full 20 s matrix is `make interop`.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import cosim
from spacerobot import config as cfg
from spacerobot.variants import INITIAL_DEVIATION
from verification import interop
from verification.export_cofmupy import configuration

pytestmark = pytest.mark.fmu
CASE = "fsmc-nominal"
H = 1e-3
STOP = 0.5  # s: every effect measured here shows from the first steps on


def _first_order(engine, master, stop, coarse_run=None, prefix="Plant.q."):
    """(difference at h, ratio of the differences at h and h/2) over ``stop`` seconds;
    ``coarse_run``: the engine's run at h if already made."""
    coarse_run = coarse_run or engine(stop, H)
    coarse = interop.difference(coarse_run.result, master(stop, H).result, prefix, H)
    fine = interop.difference(engine(stop, H / 2).result, master(stop, H / 2).result, prefix,
                              H / 2)
    return coarse, coarse / fine


@pytest.fixture(scope="module")
def matrix(ssp):
    """A matrix of STOP seconds, whose cached master runs every test shares."""
    return interop.Matrix(ssp, CASE, STOP, H, STOP, log=lambda *_: None)


@pytest.fixture(scope="module")
def master(matrix):
    return matrix.master


def test_our_jacobi_differs_from_our_master_at_first_order(ssp, master):
    d, ratio = _first_order(lambda s, h: interop.run_jacobi(ssp, CASE, s, h), master, STOP)
    # one step of control delay at 1 ms: observed Plant.q 3.9e-5 over 0.2 s, 1.1e-4 over 1 s
    assert 0 < d < 2e-4, d
    assert 1.8 <= ratio <= 2.2, ratio


def test_libcosim_is_our_jacobi_schedule(ssp):
    pytest.importorskip("libcosimpy")
    lc = interop.run_libcosim(ssp, CASE, STOP, H)
    jac = interop.run_jacobi(ssp, CASE, STOP, H)
    # the same schedule on the same nanosecond clock (cosim.algorithm.Jacobi is libcosim's):
    # the matrix measures them equal; SAME (1e-9) is its threshold of "the same values"
    for _, prefix, _ in interop.COMPARED:
        assert interop.difference(lc.result, jac.result, prefix, H) <= 1e-9


def test_fmpy_simulate_ssp_ignores_the_bindings_and_the_matrix_says_so(ssp, matrix, master):
    ref = master(STOP, H)
    plain = interop.run_fmpy(ssp, CASE, STOP, H, with_parameter_set=False)
    # rows labelled t hold t + h: after the shift the input-free Trajectory is ours exactly
    assert interop.difference(plain.result, ref.result, "Trajectory.", H) <= 1e-12
    t, dq = interop.first_common(plain.result, ref.result, "Plant.q.", H)
    assert t == pytest.approx(H)
    np.testing.assert_allclose(dq, -INITIAL_DEVIATION, rtol=0, atol=1e-5)
    assert plain.plant_u0 == {f"u.{c}": 0.0 for c in cfg.CHANNELS}  # inputs start at 0
    row = matrix.cells("fmpy", plain, plain, plain)
    assert row["bindings"].startswith("no: Plant.q − ours at t = 0.001 s is −INITIAL_DEVIATION")
    assert "simulate_ssp never applies them" in row["bindings"]


@pytest.mark.slow
def test_fmpy_with_parameter_set_is_first_order(ssp, master):
    def engine(s, h):
        return interop.run_fmpy(ssp, CASE, s, h, with_parameter_set=True)
    run = engine(STOP, H)
    t, dq = interop.first_common(run.result, master(STOP, H).result, "Plant.q.", H)
    assert np.abs(dq).max() < 1e-5  # bindings applied: one step of motion apart at most
    d, ratio = _first_order(engine, master, STOP, run)
    # Jacobi and inputs at 0 in the first step (75 N.m of actuation missing for one step)
    assert 0 < d < 1e-3, d
    assert 1.8 <= ratio <= 2.2, ratio
    # ... and nothing else: given our inputs at t0, it is our Jacobi run (measured 6e-17 in q,
    # 7e-14 in u over 0.5 s; fmpy's accumulated time t += h is all that may differ)
    fed = interop.run_fmpy(ssp, CASE, STOP, H, with_parameter_set=True, initial_inputs=True)
    jac = interop.run_jacobi(ssp, CASE, STOP, H)
    assert interop.difference(fed.result, jac.result, "Plant.q.", H) <= 1e-12
    assert interop.difference(fed.result, jac.result, "Controller.u.", H) <= 1e-9


def test_fmpy_cannot_set_a_string_and_reads_false_as_true():
    typed = interop.fmpy_typed_values()
    assert typed == {"String": "raises 'Unsupported type: String'", "Boolean": "sets True"}


def test_fmpy_parameter_set_names_and_types(ssp):
    pset = interop.fmpy_parameter_set(cosim.read_system_description(ssp, "smc-disturbance"))
    by_name = {p.name: p for p in pset.parameters}
    assert by_name["Controller.mode"].value == "SMC"
    assert by_name["Controller.mode"].type == "String"
    assert by_name["Disturbance.enabled"].value is True
    assert by_name["Plant.q0.x"].value == pytest.approx(cfg.Q_START[0] + INITIAL_DEVIATION[0])


def test_cofmupy_configuration_carries_the_case_and_the_initial_inputs(ssp):
    system = cosim.read_system_description(ssp, CASE)
    config, api = configuration(system, 2.0)
    assert [f["id"] for f in config["fmus"]] == list(system.components)
    assert len(config["connections"]) == len(system.connections)
    init = {f["id"]: f["initialization"] for f in config["fmus"]}
    ref = cosim.simulate(ssp, variant=CASE, stop=H, step=H)
    for c in system.connections:  # every input starts at its source's value at t0
        assert init[c.end_element][c.end_connector] == ref[f"{c.start_element}."
                                                          f"{c.start_connector}"][0], str(c)
    for name, comp in system.components.items():
        for p, v in comp.parameters.items():
            if isinstance(v, (bool, str)):
                assert api["typed_parameters"][name][p][1] == v
            else:
                assert init[name][p] == v
    assert api["sequence_order"] == [[n] for n in cosim.CoSimulation(system).order]


@pytest.mark.slow
def test_cofmupy_in_its_own_venv(ssp, master, tmp_path_factory):
    try:
        interop.ensure_cofmupy_venv(interop.DEFAULT_VENV)
    except interop.EngineUnavailable as exc:
        pytest.skip(f"CoFmuPy venv not available: {exc}")
    work = tmp_path_factory.mktemp("cofmupy")

    def engine(s, h):
        return interop.run_cofmupy(ssp, CASE, s, h, interop.DEFAULT_VENV, use_api=True, work=work)
    run = engine(STOP, H)
    ref = master(STOP, H)
    assert interop.difference(run.result, ref.result, "Trajectory.", 1e-3) <= 1e-12
    u0 = {k.split(".", 1)[1]: ref.result[k][0] for k in ref.result if k.startswith("Controller.u.")}
    assert run.plant_u0 == pytest.approx(u0, abs=1e-12)  # the exported initial inputs
    # Gauss-Seidel by our order, but the Controller's error integral advances with the inputs
    # of the step's end (CoFmuPy sets inputs, then steps): first order, observed 9.7e-8 over
    # 0.2 s at 1 ms
    d, ratio = _first_order(engine, master, STOP, run)
    assert 0 < d < 1e-5, d
    assert 1.8 <= ratio <= 2.2, ratio
    # ... and nothing else: with the integral made negligible in both, the same values
    # (measured 7e-15 in q, 2.5e-12 in u over 1 s; bounds: rounding of 500 steps)
    off = interop.integral_gain_off()
    cof = interop.run_cofmupy(ssp, CASE, STOP, H, interop.DEFAULT_VENV, use_api=True,
                              work=work, overrides=off)
    ours = interop.run_master(ssp, CASE, STOP, H, overrides=off)
    assert interop.difference(cof.result, ours.result, "Plant.q.", H) <= 1e-12
    assert interop.difference(cof.result, ours.result, "Controller.u.", H) <= 1e-9
    # the typed parameters in the JSON itself: what CoFmuPy 1.0.0 answers
    config = work / f"{CASE}.json"
    typed = json.loads(interop._cofmupy(interop.cofmupy_python(interop.DEFAULT_VENV),
                                        "probe", config))
    assert typed["Controller.mode"][1] == "TypeError: must be real number, not str"
    assert "fatal" in typed["Disturbance.enabled"][1]


def test_c_host_plan_is_our_gauss_seidel_schedule(ssp):
    # verification/export_chost.py lowers the SSD to fmi2host's plan: our master's FMU order,
    # every parameter-set value typed, and per FMU its feedthrough inputs set before its outputs
    # are read; the inputs no output depends on (the Plant's u and d) set after every read.
    from verification.export_chost import plan
    system = cosim.read_system_description(ssp, "smc-disturbance")
    order = cosim.CoSimulation(system).order
    lines = plan(system, 0.0, 2.0, H).splitlines()
    assert lines[0] == "fmi2host-plan 2" and lines[-1] == "end" and f"experiment 0.0 2.0 {H!r}" in lines
    assert [ln.split()[1] for ln in lines if ln.startswith("fmu ")] == order
    starts = [ln for ln in lines if ln.startswith("start ")]
    assert len(starts) == sum(len(c.parameters) for c in system.components.values())
    assert "start Controller String mode SMC" in starts
    assert "start Disturbance Boolean enabled true" in starts
    ops = [ln.split()[:2] for ln in lines if ln.startswith(("get ", "set "))]
    gets = [name for op, name in ops if op == "get"]
    assert gets == order  # one Real read per FMU, in our order
    last_get = max(i for i, (op, _) in enumerate(ops) if op == "get")
    plant_sets = [i for i, (op, name) in enumerate(ops) if op == "set" and name == "Plant"]
    assert plant_sets and min(plant_sets) > last_get
    controller_set = ops.index(["set", "Controller"])
    assert controller_set < ops.index(["get", "Controller"])
    assert ops.index(["get", "Plant"]) < controller_set  # it reads q at t_n, not t_n-1
    record = next(ln for ln in lines if ln.startswith("record ")).split()[1:]
    assert record[:len(cosim.CoSimulation(system).record_columns)] == \
        cosim.CoSimulation(system).record_columns


def test_the_c_host_row_is_measured_against_our_master_with_the_native_fmus(ssp):
    missing = interop.c_host()
    if missing:
        pytest.skip(f"the C host row cannot run here: {missing}")
    m = interop.Matrix(ssp, CASE, STOP, H, 0.2, log=lambda *_: None)
    notes = []
    interop.add_c_host(m, notes, interop.DEFAULT_NATIVE_SSP, interop.DEFAULT_HOST)
    row = m.rows[-1]
    assert row["engine"].startswith("c-host: `fmi2host --system PLAN`")
    assert row["dq"] == 0 and row["du"] == 0
    assert row["cause"].startswith("none: bit for bit against our master with the native FMUs")
    assert "Controller.mode = 'FSMC', Disturbance.enabled = false" in row["strings"]
    assert row["bindings"].startswith("yes")
    assert "reference_wall" in row and notes
    from verification.export_chost import plan
    system = cosim.read_system_description(interop.DEFAULT_NATIVE_SSP, CASE)
    recorded = next(ln for ln in plan(system, 0.0, STOP, H).splitlines()
                    if ln.startswith("record ")).split()[1:]  # what the plan records by default
    assert row["wall_note"].startswith(f"recording 1 column instead of {len(recorded)} ")


def test_the_prose_of_docs_interop_md_is_what_the_matrix_writes():
    # docs/interop.md is generated (make interop); its fixed lines, the code's place and the
    # usage under the table, must be the generator's (a rename in the package shows here)
    text = (interop.ROOT / "docs" / "interop.md").read_text()
    m = interop.Matrix("SpaceRobot.ssp", CASE, 20.0, H, 2.0, log=lambda *_: None)
    m._masters[(20.0, H, "null")] = interop.Run({}, 1.0)
    generated = m.markdown([]).splitlines()
    assert generated[3] in text.splitlines()
    assert text.splitlines()[-len(interop.USAGE):] == interop.USAGE
