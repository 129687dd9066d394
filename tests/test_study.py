"""The study end to end on a short horizon through the FMUs, and the paper's qualitative claims.

The six cases run through the co-simulation master for STOP seconds (FMUs built fresh from the
sources into a temporary folder); the claims that need the steady state (t in [20, 30] s) use the
monolithic loop, which gives the same numbers as the master bit for bit.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from fmus import build as build_fmus
from spacerobot.scenarios import CASES, INITIAL_DEVIATION, scenario
from study import metrics, paper
from study import run as study
from study.fit import case_itae
from cosim.recorder import read_csv
from spacerobot.config import CHANNELS, COORDINATES
from spacerobot.simulation import simulate

STOP = 4.0

pytestmark = [pytest.mark.fmu, pytest.mark.slow]


@pytest.fixture(scope="session")
def study_ssp(tmp_path_factory):
    """SpaceRobot.ssp with the four FMUs, built from the sources into a temporary folder."""
    out = tmp_path_factory.mktemp("study_build")
    for identifier in build_fmus.FMUS:
        build_fmus.build_fmu(identifier, out)
    return build_fmus.build_ssp(out)


@pytest.fixture(scope="session")
def short_study(study_ssp, tmp_path_factory):
    """Output folder of ``python -m study`` over STOP seconds, and the loaded runs."""
    out = tmp_path_factory.mktemp("study_results")
    rc = study.main(["--ssp", str(study_ssp), "--out", str(out), "--stop", str(STOP),
                     "--jobs", "2", "--no-progress", "--window", "1"])
    assert rc == 0
    return out, {case: read_csv(out / f"{case}.csv") for case in CASES}


def _mono(case):
    r = simulate(scenario(case, INITIAL_DEVIATION), stop=30.0, step=1e-3)
    return {"t": r["time"], "e": r["q_des"] - r["q"], "u": r["u"]}


@pytest.fixture(scope="session")
def long_runs():
    """30 s monolithic runs (steady state = the last 10 s)."""
    cases = ("fsmc-nominal", "fsmc-disturbance", "smc-nominal", "smc-disturbance")
    with ProcessPoolExecutor(2) as pool:
        return dict(zip(cases, pool.map(_mono, cases)))


def test_study_writes_every_output(short_study):
    out, _ = short_study
    for name in [f"{c}.csv" for c in CASES] + ["itae.csv", "itae.md", "report.md",
                                                "steady_state.md", "chattering.md"]:
        assert (out / name).is_file(), name
    pngs = ["fig3c_fuzzy_map", "fig6_desired", "fig7_tracking", "fig8_actuation",
            "fig9_sliding", "fig10_disturbance", "fig11_fsmc_vs_smc"]
    report = (out / "report.md").read_text()
    for png in pngs:
        assert (out / f"{png}.png").stat().st_size > 10_000, png
        assert f"]({png}.png)" in report, png
    assert not list(out.glob("*.tmp")) and not list(out.glob("*.partial"))


def test_itae_csv_has_the_paper_rows_and_columns(short_study):
    out, _ = short_study
    lines = (out / "itae.csv").read_text().splitlines()
    assert lines[0] == "case,x,y,z,phi,theta,psi,th1,th2,th3"
    assert [ln.split(",")[0] for ln in lines[1:]] == list(paper.CASES)
    values = np.array([[float(v) for v in ln.split(",")[1:]] for ln in lines[1:]])
    assert values.shape == (6, 9) and np.all(np.isfinite(values)) and np.all(values > 0)


def test_cosimulation_itae_equals_the_monolithic_loop(short_study):
    out, runs = short_study
    data = runs["fsmc-nominal"]
    ours = metrics.itae(data["time"], metrics.tracking_error(data))
    mono = case_itae("fsmc-nominal", INITIAL_DEVIATION, STOP, 1e-3)
    np.testing.assert_allclose(ours, mono, rtol=1e-12, atol=0)


def test_runs_start_at_the_fitted_deviation(short_study):
    _, runs = short_study
    for case, data in runs.items():
        dev = [data[f"Plant.q.{c}"][0] - data[f"Trajectory.q_des.{c}"][0] for c in COORDINATES]
        np.testing.assert_allclose(dev, INITIAL_DEVIATION, rtol=1e-9, err_msg=case)


def test_fsmc_nominal_itae_is_proportional_to_the_deviation(short_study):
    # the claim behind the fit: the same linear error ODE for every coordinate
    _, runs = short_study
    data = runs["fsmc-nominal"]
    k = metrics.itae(data["time"], metrics.tracking_error(data)) / INITIAL_DEVIATION
    assert k.max() / k.min() < 1.01


def test_errors_converge(short_study):
    _, runs = short_study
    for case, data in runs.items():
        t, e = data["time"], np.abs(metrics.tracking_error(data))
        late = e[t >= STOP - 1.0].max(axis=0)
        assert np.all(late < 0.35 * e[0]), (case, late / e[0])
        # and |e| decreases: the last second is below the first second, every coordinate
        assert np.all(late < e[t <= 1.0].max(axis=0)), case


def test_sliding_surfaces_converge(short_study):
    _, runs = short_study
    for case, data in runs.items():
        s = np.abs(np.column_stack([data[f"Controller.s.{c}"] for c in COORDINATES]))
        if case.endswith("disturbance"):  # a persistent disturbance keeps s off zero, bounded
            assert np.all(s[-1] < s[0]), case
        else:
            assert np.all(s[-1] < 0.05 * s[0]), case


def test_fsmc_chatters_far_less_than_smc(short_study):
    _, runs = short_study
    for cond in paper.CONDITIONS:
        f, s = runs[f"fsmc-{cond}"], runs[f"smc-{cond}"]
        tv_f = metrics.total_variation_rate(f["time"], metrics.control(f))
        tv_s = metrics.total_variation_rate(s["time"], metrics.control(s))
        assert np.all(tv_s > 100 * tv_f), (cond, tv_s / tv_f)
        hf_f = metrics.high_frequency_share(f["time"], metrics.control(f))
        hf_s = metrics.high_frequency_share(s["time"], metrics.control(s))
        assert np.all(hf_f < 1e-3) and np.all(hf_s > 0.5), (cond, hf_f, hf_s)


def test_disturbance_raises_itae(long_runs):
    itae = {c: metrics.itae(r["t"], r["e"]) for c, r in long_runs.items()}
    assert np.all(itae["fsmc-disturbance"] > itae["fsmc-nominal"])
    assert itae["smc-disturbance"].sum() > itae["smc-nominal"].sum()


def test_fsmc_steady_state_within_the_paper_bounds(long_runs):
    for case in ("fsmc-nominal", "fsmc-disturbance"):
        r = long_runs[case]
        peak = dict(zip(CHANNELS, metrics.steady_state_peak(r["t"], r["u"], 10.0)))
        for group, channels, bound, _ in paper.STEADY_STATE_BOUNDS:
            assert max(peak[c] for c in channels) <= bound, (case, group, peak)


def test_smc_steady_state_chatters_beyond_the_bounds(long_runs):
    # the paper's bounds hold for FSMC only: the sign term switches by G H_ii every step
    r = long_runs["smc-nominal"]
    peak = dict(zip(CHANNELS, metrics.steady_state_peak(r["t"], r["u"], 10.0)))
    assert max(peak[c] for c in ("force_x", "force_y", "force_z")) > 1.0


def test_deviation_is_a_parameter_of_the_study(ssp, tmp_path):
    deviation = [0.1, 0, 0, 0, 0, 0, 0, 0, -0.2]
    status = study.run_case(str(ssp), "smc-parametric", str(tmp_path), stop=0.01, step=1e-3,
                            bar=False, deviation=deviation)
    assert status["complete"]
    data = read_csv(tmp_path / "smc-parametric.csv")
    start = np.array([data[f"Plant.q.{c}"][0] - data[f"Trajectory.q_des.{c}"][0]
                      for c in COORDINATES])
    np.testing.assert_allclose(start, deviation, atol=1e-15)
