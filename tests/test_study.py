"""The study end to end on a short horizon through the FMUs, and the claims of its report.

The six cases run through the co-simulation master for STOP seconds (the session's FMUs, built
fresh from the sources by conftest.py); the claims that need the steady state (t in [20, 30] s) use
six 30 s runs of the monolithic loop, which gives the same numbers as the master bit for bit
(``test_cosimulation_itae_equals_the_monolithic_loop``). The report's claims are checked twice:
computed from the runs here, independently of ``study.facts``, and against what the facts say;
the report itself is checked to render the facts and nothing else (no fixed result prose).
"""
from __future__ import annotations

import copy
import dataclasses
import json
import re
import shutil
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from cosim.recorder import read_csv
from spacerobot.config import CHANNELS, COORDINATES
from spacerobot.variants import PAPER_VARIANTS, INITIAL_DEVIATION, closed_loop
from spacerobot.simulation import simulate
from study import analysis, measures, paper, runs, report, tables
from study import run as study
from study.facts import study_facts
from study.fit import DIGITS, case_itae

STOP = 4.0
LONG = 30.0  # the report's horizon (spacerobot.variants.STOP_TIME)
WINDOW = 10.0
RUN = {"ssp": "SpaceRobot.ssp", "out": "results", "jobs": 2, "wall_runs": 1.0, "walls": None,
       "cores": 2, "wall_total": 2.0}
FIGURES = {k: f"{k}.png" for k in ("fig3c", "fig6", "fig7", "fig8", "fig9", "fig10", "fig11",
                                     "fig11zoom")}

pytestmark = [pytest.mark.fmu, pytest.mark.slow]


@pytest.fixture(scope="session")
def short_study(ssp, tmp_path_factory):
    """Output folder of ``python -m study`` over STOP seconds, and the loaded runs."""
    out = tmp_path_factory.mktemp("study_results")
    rc = study.main(["--ssp", str(ssp), "--out", str(out), "--stop", str(STOP),
                     "--jobs", "2", "--no-progress", "--window", "1"])
    assert rc == 0
    return out, {case: read_csv(out / f"{case}.csv") for case in PAPER_VARIANTS}


def _mono(case, stop=LONG, scn=None):
    return analysis.signals_from_simulation(
        simulate(scn or closed_loop(case, INITIAL_DEVIATION), stop=stop, step=1e-3))


@pytest.fixture(scope="session")
def long_runs():
    """The six cases over 30 s, monolithic: {case: Signals} (steady state = the last 10 s)."""
    with ProcessPoolExecutor(2) as pool:
        return dict(zip(PAPER_VARIANTS, pool.map(_mono, PAPER_VARIANTS)))


def _facts(runs, loops=None, window=WINDOW):
    res = analysis.analyse(runs, window)
    loops = loops or {c: closed_loop(c, res["deviation"][c]) for c in PAPER_VARIANTS}
    return res, study_facts(res, loops, dict(RUN))


def _render(res, facts):
    sections = {"itae": tables.itae_markdown(res, facts, 3),
                "steady": tables.steady_markdown(res, facts, 3),
                "chattering": tables.chattering_markdown(res, facts, 3)}
    return report.render(facts, sections, FIGURES)


@pytest.fixture(scope="session")
def long_facts(long_runs):
    """(res, facts, report text) of the 30 s runs: what `make run` reports."""
    res, facts = _facts(long_runs)
    return res, facts, _render(res, facts)


def test_study_writes_every_output(short_study):
    out, _ = short_study
    for name in [f"{c}.csv" for c in PAPER_VARIANTS] + ["itae.csv", "itae.md", "report.md",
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
    assert [ln.split(",")[0] for ln in lines[1:]] == list(paper.PAPER_VARIANTS)
    values = np.array([[float(v) for v in ln.split(",")[1:]] for ln in lines[1:]])
    assert values.shape == (6, 9) and np.all(np.isfinite(values)) and np.all(values > 0)


def test_cosimulation_itae_equals_the_monolithic_loop(short_study):
    out, runs = short_study
    data = runs["fsmc-nominal"]
    ours = measures.itae(data["time"], measures.tracking_error(data))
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
    k = measures.itae(data["time"], measures.tracking_error(data)) / INITIAL_DEVIATION
    assert k.max() / k.min() < 1.01


def test_errors_converge(short_study):
    _, runs = short_study
    for case, data in runs.items():
        t, e = data["time"], np.abs(measures.tracking_error(data))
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
        tv_f = measures.total_variation_rate(f["time"], measures.control(f))
        tv_s = measures.total_variation_rate(s["time"], measures.control(s))
        assert np.all(tv_s > 100 * tv_f), (cond, tv_s / tv_f)
        hf_f = measures.high_frequency_share(f["time"], measures.control(f))
        hf_s = measures.high_frequency_share(s["time"], measures.control(s))
        assert np.all(hf_f < 1e-3) and np.all(hf_s > 0.5), (cond, hf_f, hf_s)


def test_fitted_row_equals_table4_within_the_fit_rounding(long_runs, long_facts):
    # Table 4's FSMC-nominal row is the fit's target (ITAE_i = K |dev_i|, dev_i = Table4_i / K),
    # so the only gap is the fitted deviation's rounding to DIGITS significant digits: half a
    # unit of its last digit relative to dev_i; + 1e-5 for the fit's iteration residual
    # (measured: |ratio - 1| uses at most 95 % of the rounding, on x).
    r = long_runs["fsmc-nominal"]
    ratio = measures.itae(r.t, r.e) / paper.table4("fsmc-nominal")
    dev = np.abs(INITIAL_DEVIATION)
    half_unit = 0.5 * 10.0 ** (np.floor(np.log10(dev)) - DIGITS + 1) / dev
    assert np.all(np.abs(ratio - 1.0) <= half_unit + 1e-5), (ratio - 1.0) / half_unit
    _, facts, text = long_facts
    assert facts["fit"]["same_horizon"] and facts["setup"]["deviation_is_fitted"]
    assert facts["fit"]["within_rounding"] == [True] * len(COORDINATES)
    np.testing.assert_allclose(facts["table4"]["fsmc-nominal"]["ratio"], ratio, rtol=1e-15)
    assert f"fitted deviation in {len(COORDINATES)}/{len(COORDINATES)} columns" in text


def test_fsmc_lower_than_smc_is_what_the_report_says(long_runs, long_facts):
    _, facts, text = long_facts
    itae = {c: measures.itae(r.t, r.e) for c, r in long_runs.items()}
    for cond in paper.CONDITIONS:
        ours = itae[f"fsmc-{cond}"] < itae[f"smc-{cond}"]
        theirs = paper.table4(f"fsmc-{cond}") < paper.table4(f"smc-{cond}")
        got = facts["headline"]["conditions"][cond]
        assert got["ours"] == ours.tolist() and got["paper"] == theirs.tolist(), cond
        assert f"{ours.sum()}/9 ({cond})" in text
        # the report's claim at 30 s: our SMC has the smaller ITAE in every column (the
        # paper's headline is not reproduced), Table 4's in 1 to 3 columns per condition
        assert not ours.any(), (cond, itae[f"smc-{cond}"] / itae[f"fsmc-{cond}"])
    assert [facts["headline"]["conditions"][c]["paper_count"] for c in paper.CONDITIONS] == [
        8, 6, 7]
    # the disturbance paragraph states the disturbance counts (it once said 7/9, Table 4's
    # parametric count, for the disturbance case)
    assert "FSMC < SMC holds in 0/9 columns here" in text
    assert "while the paper reports FSMC better in 6/9 columns" in text
    assert facts["headline"]["verdict"] == "not reproduced"
    assert "**We do not reproduce it**" in text and "**Reproduced**" not in text


def test_steady_state_bounds_are_what_the_report_says(long_runs, long_facts):
    _, facts, text = long_facts
    for case, r in long_runs.items():
        peak = dict(zip(CHANNELS, np.abs(r.u[r.t >= r.t[-1] - WINDOW - 1e-9]).max(axis=0)))
        within = {g: bool(max(peak[c] for c in chs) <= b)
                  for g, chs, b, _ in paper.STEADY_STATE_BOUNDS}
        assert facts["steady"]["cases"][case]["groups"] == within, case
        # the report's claim: FSMC within every bound; SMC's sign term switches by G H_ii
        # every step (about 13 N of thrust), far outside them
        assert all(within.values()) == case.startswith("fsmc"), (case, peak)
        assert f"{case} {'yes' if all(within.values()) else 'no'}" in text


def test_chattering_ratios_are_what_the_report_says(long_runs, long_facts):
    _, facts, text = long_facts
    tv = {c: np.abs(np.diff(r.u, axis=0)).sum(axis=0) / (r.t[-1] - r.t[0])
          for c, r in long_runs.items()}
    for cond in paper.CONDITIONS:
        ratio = tv[f"smc-{cond}"] / tv[f"fsmc-{cond}"]
        got = facts["chattering"]["conditions"][cond]
        np.testing.assert_allclose(got["ratio"], ratio, rtol=1e-12)  # same sums
        assert np.all(ratio > 1000), (cond, ratio)  # measured: 1.8e3 (tau1) to 5.6e4
        assert f"{got['median']:.0f}× ({cond})" in text
    assert facts["chattering"]["reproduced"] and "**reproduced** (Fig. 11)" in text


def test_sliding_surface_claims_are_what_the_runs_show(long_runs, long_facts):
    _, facts, _ = long_facts
    sl = facts["sliding"]
    a = {c: np.abs(long_runs[c].s) for c in ("fsmc-nominal", "smc-nominal")}
    top = max(v.max() for v in a.values())
    # |s| <= its value at t = 0 < 1 throughout: the regime where sgn(s) beats f(s) = s
    assert all(np.all(v <= v[0]) for v in a.values()) and sl["never_above_start"]
    assert sl["nominal_max"] == pytest.approx(top, rel=1e-15) and top < 1 and sl["below_one"]
    # FSMC: |s| non-increasing up to rounding (measured rise 1.2e-9 of 0.26); SMC: rises only
    # in the switching band, by one step of the sign term G h (measured 1.001 G h)
    assert np.diff(a["fsmc-nominal"], axis=0).max() < 1e-8 and sl["fsmc_monotone"]
    g_h = 0.1 * 1e-3
    assert np.diff(a["smc-nominal"], axis=0).max() == pytest.approx(sl["smc_rise"])
    assert sl["smc_rise"] < 1.05 * g_h and sl["g_h"] == pytest.approx(g_h)
    # SMC reaches s = 0 in finite time, FSMC decays exponentially at Ks + G = 2.1 /s
    t = long_runs["fsmc-nominal"].t
    reach = {c: max(t[np.argmax(v[:, i] <= 1e-3 * v[0, i])] for i in range(v.shape[1]))
             for c, v in a.items()}
    assert reach == pytest.approx({c: sl["reach"][c] for c in reach})  # first crossing
    assert reach["smc-nominal"] < 1.0 < reach["fsmc-nominal"]
    assert reach["fsmc-nominal"] == pytest.approx(np.log(1e3) / 2.1, rel=2e-3)  # measured 0.15 %


def test_disturbance_claims_are_what_the_runs_show(long_runs, long_facts):
    _, facts, text = long_facts
    itae = {c: measures.itae(r.t, r.e) for c, r in long_runs.items()}
    d = facts["disturbance"]
    fsmc = itae["fsmc-disturbance"] / itae["fsmc-nominal"]
    assert np.all(fsmc > 1) and d["fsmc"]["n_raised"] == 9  # raises every FSMC column
    assert d["fsmc"]["argmax"] == COORDINATES[int(np.argmax(fsmc))] == d["lightest"] == "th3"
    smc = itae["smc-disturbance"] / itae["smc-nominal"]
    changed = [c for c, g in zip(COORDINATES, smc) if abs(g - 1) > 0.1]
    # SMC moves only where |H^-1 tau_d| exceeds G (the sign term rejects the rest)
    assert d["smc_changed"] == changed == d["a_d_exceeds_g"] == ["th3"] and d["same_columns"]
    assert "exactly where the disturbance acceleration" in text
    # every error converges without disturbance; with it a bounded residual remains
    for case, r in long_runs.items():
        worst = np.max(np.abs(r.e[r.t >= r.t[-1] - WINDOW - 1e-9]).max(axis=0) / np.abs(r.e[0]))
        category = facts["convergence"]["cases"][case]["category"]
        assert category == ("bounded" if case.endswith("disturbance") else "vanishes"), case
        assert (worst < 1e-2) == (category == "vanishes") and worst < 1, (case, worst)


def test_facts_are_plain_data(long_facts):
    _, facts, _ = long_facts
    assert json.loads(json.dumps(facts, allow_nan=False)) == facts


def test_the_report_follows_its_facts(long_facts):
    res, facts, text = long_facts
    assert _render(res, facts) == text  # a pure function of the facts
    fake = copy.deepcopy(facts)
    fake["setup"]["gains"]["Kp"].update(value=4.0, values=[4.0] * 9)
    for cond in fake["headline"]["conditions"].values():
        cond.update(ours=[True] * 9, ours_count=9)
    fake["headline"].update(verdict="reproduced", smc_smaller={c: 0 for c in paper.CONDITIONS})
    fake["chattering"]["reproduced"] = False
    fake["setup"]["deviation_is_fitted"] = False
    fake["steady"]["cases"]["smc-nominal"]["within"] = True
    fake["disturbance"]["same_columns"] = False
    changed = _render(res, fake)
    for before, after in (("Kp = 3,", "Kp = 4,"), ("**We do not reproduce it**", "**Reproduced**"),
                          ("0/9 (nominal)", "9/9 (nominal)"),
                          ("**reproduced** (Fig. 11)", "**not reproduced**"),
                          ("by the fitted deviation", "not the fitted one"),
                          ("SMC: smc-nominal no", "SMC: smc-nominal yes"),
                          ("exactly where the disturbance", "not the same columns")):
        assert before in text and before not in changed, before
        assert after in changed and after not in text, after
    # the tables render the same facts: FSMC < SMC per column is now "yes" everywhere
    assert "| nominal | ours | yes | yes |" in changed


def test_a_different_gain_reaches_the_report():
    def with_kp(case, kp):
        scn = closed_loop(case, INITIAL_DEVIATION)
        gains = dataclasses.replace(scn.controller.gains, kp=np.full(9, kp))
        return dataclasses.replace(scn, controller=dataclasses.replace(scn.controller,
                                                                       gains=gains))

    scns = {c: with_kp(c, 4.0) for c in PAPER_VARIANTS}
    with ProcessPoolExecutor(2) as pool:
        runs = dict(zip(PAPER_VARIANTS, pool.map(_mono, PAPER_VARIANTS, [1.0] * len(PAPER_VARIANTS), scns.values())))
    res, facts = _facts(runs, scns, window=0.5)
    text = _render(res, facts)
    assert facts["setup"]["kp_from_runs"]["matches"] and "Kp = 4," in text
    assert "Kp = 3" not in text and "**Warning**" not in text
    # gains stated that the runs did not use are flagged, not silently printed
    _, wrong = _facts(runs, window=0.5)  # the default loops: Kp = 3
    assert not wrong["setup"]["kp_from_runs"]["matches"]
    assert "**Warning**: the recorded |s(0)| / |e(0)| differs from the stated Kp" in _render(
        res, wrong)


def test_the_template_states_no_number_of_its_own():
    # every digit of the template is in a fact ({{ }}, {% %}), a reference to the paper
    # (Eq., Fig., Table) or the math of the argument: a number about our results cannot hide
    text = (report.TEMPLATES / report.TEMPLATE).read_text()
    text = re.sub(r"\{\{.*?\}\}|\{%.*?%\}|\{#.*?#\}", "", text, flags=re.S)
    text = re.sub(r"\b(Eq|Fig|Table)s?\.?\s*\d+[a-z]?(\s*[-–,/]\s*\d+[a-z]?)*", "", text)
    for math in ("(0)", "t = 0", "s = 0", "= 0)", "|s| < 1", "|s| > 1", "1/(2h)", "RK4", "[0, "):
        text = text.replace(math, "")
    left = [line for line in text.splitlines() if re.search(r"\d", line)]
    assert not left, left


def test_deviation_is_a_parameter_of_the_study(ssp, tmp_path):
    deviation = [0.1, 0, 0, 0, 0, 0, 0, 0, -0.2]
    status = runs.run_case(str(ssp), "smc-parametric", str(tmp_path), stop=0.01, step=1e-3,
                            bar=False, deviation=deviation)
    assert status["complete"]
    data = read_csv(tmp_path / "smc-parametric.csv")
    start = np.array([data[f"Plant.q.{c}"][0] - data[f"Trajectory.q_des.{c}"][0]
                      for c in COORDINATES])
    np.testing.assert_allclose(start, deviation, atol=1e-15)


def test_a_kept_run_holds_the_numbers_of_its_csv_bit_for_bit(ssp, tmp_path):
    """The study analyses the runs from memory (``keep``); ``--analyse-only`` reads the CSVs:
    both must see the same doubles, or the two paths would report different ITAEs."""
    status = runs.run_case(str(ssp), "smc-disturbance", str(tmp_path), 0.2, 1e-3, bar=False,
                            keep=True)
    kept, written = status["columns"], read_csv(tmp_path / "smc-disturbance.csv")
    assert list(kept) == list(written) == ["time", *runs.RECORD]
    assert all(np.array_equal(kept[k], written[k]) for k in kept) and len(kept["time"]) == 201
    assert status["complete"] and status["rows"] == 201
    plain = runs.run_case(str(ssp), "smc-disturbance", str(tmp_path / "plain"), 0.2, 1e-3,
                           bar=False)
    assert "columns" not in plain
    assert (tmp_path / "plain" / "smc-disturbance.csv").read_bytes() == \
        (tmp_path / "smc-disturbance.csv").read_bytes()


def test_the_study_from_memory_equals_its_analysis_of_the_csvs(short_study, tmp_path):
    out, _ = short_study
    again = tmp_path / "again"
    shutil.copytree(out, again)
    assert study.main(["--out", str(again), "--analyse-only", "--window", "1", "--jobs", "2"]) == 0
    for name in ("itae.csv", "itae.md", "steady_state.md", "chattering.md"):
        assert (again / name).read_text() == (out / name).read_text(), name


def test_no_figures_writes_the_tables_and_a_report_without_pictures(short_study, tmp_path):
    out, _ = short_study
    again = tmp_path / "again"
    shutil.copytree(out, again)
    assert list(again.glob("fig*.png")) and list(again.glob("motion-*.gif"))
    assert study.main(["--out", str(again), "--analyse-only", "--no-figures", "--window", "1"]) == 0
    assert not [*again.glob("fig*.png"), *again.glob("motion-*.gif"), *again.glob("viewer-*.html")]
    report_text = (again / "report.md").read_text()
    assert "![" not in report_text and "Not drawn in this run (`--no-figures`)" in report_text
    for name in ("itae.csv", "itae.md", "steady_state.md", "chattering.md"):
        assert (again / name).read_text() == (out / name).read_text(), name


def test_the_horizon_row_states_the_largest_change_not_the_median(long_runs, long_facts):
    # the report once said "change by at most 2.3 %" where 2.3 % was a median and one entry
    # (fsmc-parametric th1) changed by 9.5 %
    _, facts, text = long_facts
    change = {c: np.abs(1 - measures.itae(r.t, r.e, 20.0) / measures.itae(r.t, r.e))
              for c, r in long_runs.items() if not c.endswith("disturbance")}
    case = max(change, key=lambda c: change[c].max())
    top = change[case].max()
    column = COORDINATES[int(np.argmax(change[case]))]
    assert f"change by at most {100 * top:.1f} % ({case} {column};" in text
    assert facts["horizon_sensitivity"]["undisturbed_max_change"] == pytest.approx(top)


def _planted(long_runs, case, channel, value, after):
    """The runs with ``case``'s actuation ``channel`` set to ``value`` for t >= ``after``."""
    r = long_runs[case]
    u = r.u.copy()
    u[r.t >= after, CHANNELS.index(channel)] = value
    return {**long_runs, case: r._replace(u=u)}


def _fig8_title(signals, tmp_path, monkeypatch) -> str:
    from study import figures
    titles = []

    def keep_title(fig, out):
        titles.append(fig._suptitle.get_text())
        import matplotlib.pyplot as plt
        plt.close(fig)
        return out

    monkeypatch.setattr(figures, "_save", keep_title)
    data = {"time": signals.t, **{f"Controller.u.{ch}": signals.u[:, k]
                                  for k, ch in enumerate(CHANNELS)}}
    figures.fig8_actuation(data, tmp_path / "fig8.png", "fsmc-nominal", window=WINDOW)
    return titles[0]


def test_a_planted_excursion_flips_the_bounds_verdict_in_title_and_report(long_runs, long_facts,
                                                                          tmp_path, monkeypatch):
    """tau2 leaves +-0.5 N m at t = 15-16 s in fsmc-nominal (0.5186 N m): the report and the
    Fig. 8 title say so and say that it is within the bounds over [20, 30] s; a planted
    excursion inside that window (tau1 = -0.7 N m: negative, so max(u) would miss it) flips both
    the sentence and the title, and the steady-state table."""
    _, facts, text = long_facts
    b = facts["steady"]["cases"]["fsmc-nominal"]["bounds"]
    assert b["within_window"] and b["last_channel"] == "tau2"
    assert 15.0 < b["last_outside"] < 17.0 and b["last_value"] == pytest.approx(0.5186, abs=1e-4)
    before = _fig8_title(long_runs["fsmc-nominal"], tmp_path, monkeypatch)
    assert "within them over [20, 30] s" in before and "until t = " in before
    assert "is outside the paper's bounds until t = " in text
    planted = _planted(long_runs, "fsmc-nominal", "tau1", -0.7, 25.0)
    res, fake = _facts(planted)
    changed = _render(res, fake)
    assert not fake["steady"]["cases"]["fsmc-nominal"]["within"]
    assert "is outside the paper's bounds over [20, 30] s too\n(tau1 0.7 N m)" in changed
    assert "is outside the paper's bounds until t = " not in changed
    after = _fig8_title(planted["fsmc-nominal"], tmp_path, monkeypatch)
    assert after.endswith("outside the paper's bounds over [20, 30] s too (tau1)")
    assert "fsmc-nominal no" in changed and "The FSMC signals exceed a bound in fsmc-nominal" in changed


def test_the_motion_section_comes_before_the_footer(short_study):
    out, _ = short_study
    text = (out / "report.md").read_text()
    assert text.index("## Motion") < text.index("\n---\nStudy wall time")


# -- study.example: every option applies or is refused ----------------------------------------
def _arm_file(tmp_path, upper_th3: float = 0.3):
    """A robot file of the paper's arm from URDF, th3's upper limit lowered to ``upper_th3``
    rad and a [task] manoeuvre of every joint 0 -> 0.5 rad, which leaves th3's limits (a
    default manoeuvre would be clamped into them: spacerobot.config.default_manoeuvre)."""
    from pathlib import Path
    data = Path(report.__file__).parents[1] / "spacerobot" / "data"
    urdf = (data / "paper_arm.urdf").read_text()
    head, sep, tail = urdf.partition('<joint name="th3" type="revolute">')
    tail = tail.replace('upper="3.141592653589793"', f'upper="{upper_th3!r}"', 1)
    (tmp_path / "arm.urdf").write_text(head + sep + tail)
    path = tmp_path / "arm.toml"
    path.write_text('[base]\nmass = 100.0\ninertia = [30.0, 30.0, 30.0]\nmount = [0.0, 0.0, 0.5]'
                    '\n\n[arm]\nurdf = "arm.urdf"\nend_effector = "end_effector"\n'
                    '\n[task.trajectory]\nq_end = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5]\n')
    return path


def test_example_refuses_what_it_cannot_do_and_leaves_no_folder(tmp_path, capsys):
    from study import example
    out = tmp_path / "out"
    assert example.main(["--robot", "kinova", "--out", str(out)]) == 2
    assert "neither a robot file nor a known robot (panda, ur5" in capsys.readouterr().err
    assert not out.exists()
    arm = _arm_file(tmp_path)
    assert example.main(["--robot", str(arm), "--tf", "3", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--tf 3: applies to the example-robot-data arms only" in err and "[task.trajectory] tf" in err
    assert not out.exists()
    with pytest.raises(SystemExit):
        example.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    # the whole first paragraph, not its first line
    assert "run FSMC and SMC through the master, and write a short report with figures" in text
    assert "--tf is refused" in text.replace("``", "")


def test_example_clamps_its_default_manoeuvre_into_the_joint_limits():
    from study import example
    from spacerobot.urdf import ArmJoint
    joints = [ArmJoint(n, kind, (0, 0, 1), -1, (), lo, hi, 1.0, 1.0) for n, kind, lo, hi in (
        ("free", "revolute", -3.0, 3.0), ("finger", "prismatic", 0.0, 0.0208),
        ("elbow", "revolute", -3.07, -0.0698))]
    start, end, notes = example.clamped_manoeuvre(joints)
    assert start == [0.0, 0.0, -0.0698] and end == [0.5, 0.0208, pytest.approx(-0.5698)]
    for q0, q1, j in zip(start, end, joints):
        assert j.lower <= q0 <= j.upper and j.lower <= q1 <= j.upper, j.name
    assert [n.split()[0] for n in notes] == ["finger", "elbow"]
    assert notes[0] == "finger 0 -> 0.0208 m (limits [0, 0.0208])"  # its whole range


def test_example_says_a_short_stop_and_a_manoeuvre_outside_the_limits(tmp_path, capsys):
    from spacerobot import robot
    from study import example
    arm = _arm_file(tmp_path)
    assert example.manoeuvre_outside_limits(robot.load(arm)) == [
        "th3 0 -> 0.5 rad outside its limits [-3.142, 0.3]"]
    out = tmp_path / "out"
    assert example.main(["--robot", str(arm), "--stop", "0.3", "--out", str(out)]) == 0
    console = capsys.readouterr().out
    report_text = (out / "report.md").read_text()
    for said in ("before the manoeuvre ends at tf = 20 s", "th3 0 -> 0.5 rad outside its limits"):
        assert said in console and said in report_text, said
    assert "[rad s²]" in report_text and "[m s²]" in report_text
    assert "![joint tracking errors](joints.png)" in report_text
