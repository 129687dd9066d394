"""Robustness campaigns (campaigns): validation, seeding, resume after a kill, Dask = local, and
the campaign's robustness against bad input (timeouts, crashed workers, foreign files, bad
arguments), each asserting exit status, message and the files left.

Every campaign here is tiny (a few samples, 0.2-0.4 s horizons) so the file stays near two
minutes on two cores, FMU build included.
"""
from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from campaigns import analysis, definition, runner, sampling, storage, worker
from campaigns.errors import CampaignError

pytestmark = pytest.mark.fmu
ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "campaigns" / "examples" / "fsmc-vs-smc.toml"

ARMS = '[designs]\nFSMC = {"Controller.mode" = "FSMC"}\nSMC = {"Controller.mode" = "SMC"}\n'
SIGNALS = '[signals]\ne = "Trajectory.q_des.* - Plant.q.*"\nu = "Controller.u.*"\n'
METRICS = ('[metrics]\nitae = {function = "itae", signal = "e"}\n'
           'peak_u = {function = "peak_abs", signal = "u", window = 0.1}\n'
           'tv_u = {function = "total_variation_rate", signal = "u", window = 0.1}\n')
TINY = """
[campaign]
name = "tiny"
ssp = "{ssp}"
variant = "fsmc-disturbance"
seed = {seed}
samples = {samples}
stop = {stop}
step = 1e-3
{head}

[parameters]
"Plant.base.mass" = {{relative = [0.8, 1.2]}}
"Plant.link3.I??" = {{distribution = "normal", scale = "relative", std = 0.1, clip = [0.7, 1.3]}}
"Disturbance.gain" = {{distribution = "log-uniform", relative = [0.5, 3.0]}}
"Plant.q0.th2" = {{offset = [-0.05, 0.05]}}
"Controller.G.*" = {{distribution = "log-uniform", relative = [0.5, 2.0]}}
{extra}

{designs}
{tail}

[results]
worst_by = ["itae.x", "itae.th2"]
worst_count = 2
compare = {compare}
"""


def write_campaign(folder: Path, ssp: Path, seed=1, samples=3, stop=0.3, extra="",
                   name="tiny.toml", head="", designs=ARMS, compare='[["FSMC", "SMC"]]',
                   tail=SIGNALS + METRICS) -> Path:
    path = folder / name
    path.write_text(TINY.format(ssp=ssp.as_posix(), seed=seed, samples=samples, stop=stop,
                                extra=extra, head=head, designs=designs, compare=compare, tail=tail))
    return path


# -- validation: every bad input names its key, value and rule ------------------------------
HEAD = '[campaign]\nseed = 1\nsamples = 2\nstop = 0.2\nstep = 1e-3\n'
TAIL = '\n[signals]\ne = "Plant.q.*"\n[metrics]\nfinal = {function = "final_abs", signal = "e"}\n'


def problems_of(folder: Path, ssp: Path, text: str) -> list[str]:
    path = folder / "bad.toml"
    path.write_text(text)
    with pytest.raises(CampaignError) as info:
        definition.load(path, ssp)
    assert str(path) in str(info.value)  # the heading names the file
    return info.value.problems


BAD_BODIES = [  # (body after HEAD, then TAIL unless the body has [metrics]; expected text)
    ('[parameters]\n"Plant.base.mas" = {relative = [0.8, 1.2]}',
     "parameters.'Plant.base.mas': Plant has no variable 'base.mas'"),
    ('[parameters]\n"Robot.base.mass" = {relative = [0.8, 1.2]}',
     "parameters.'Robot.base.mass': no component 'Robot'"),
    ('[parameters]\n"Plant.nothing*" = {relative = [0.8, 1.2]}',
     "parameters.'Plant.nothing*': the pattern matches no variable of Plant"),
    ('[parameters]\n"mass" = {relative = [0.8, 1.2]}', "parameters.mass: must be Component."),
    ('[parameters]\n"Plant.base.mass" = {distribution = "gauss", relative = [0.8, 1.2]}',
     "parameters.'Plant.base.mass'.distribution = 'gauss': must be one of"),
    ('[parameters]\n"Plant.base.mass" = {relative = [1.2, 0.8]}',
     "parameters.'Plant.base.mass'.relative = [1.2, 0.8]: low must be < high"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8]}',
     "parameters.'Plant.base.mass'.relative = [0.8]: must be [low, high]"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8, nan]}',
     "relative = [0.8, nan]: must be [low, high], two finite numbers"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2], offset = [0, 1]}',
     "give only one of range, relative, offset"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2], scale = "offset"}',
     "relative = [...] contradicts scale = 'offset'"),
    ('[parameters]\n"Plant.q0.x" = {distribution = "log-uniform", offset = [-0.1, 0.1]}',
     "log-uniform needs low > 0"),
    ('[parameters]\n"Plant.base.mass" = {distribution = "normal", std = -1.0}',
     "parameters.'Plant.base.mass'.std = -1.0: must be > 0"),
    ('[parameters]\n"Plant.base.mass" = {distribution = "normal", scale = "absolute", std = 1}',
     "parameters.'Plant.base.mass'.mean: missing"),
    ('[parameters]\n"Plant.base.mass" = {distribution = "uniform"}',
     "distribution 'uniform' needs range, relative or offset"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2], std = 0.1}',
     "parameters.'Plant.base.mass'.std: not used by distribution 'uniform'"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2], sigma = 3}',
     "parameters.'Plant.base.mass'.sigma: unknown key (allowed: clip, distribution"),
    ('[parameters]\n"Plant.base.mass" = {values = []}',
     "parameters.'Plant.base.mass'.values = []: a grid needs a non-empty list"),
    ('[parameters]\n"Plant.base.mass" = {values = [1.0, 1.0]}', "repeated grid values"),
    ('[parameters]\n"Plant.base.mass" = 1.2',
     "parameters.'Plant.base.mass' = 1.2: must be a table"),
    ('[parameters]\n"Controller.mode" = {values = [1.0]}',
     "Controller.mode is a String; only Real parameters can vary"),
    ('[parameters]\n"Plant.base.Ixy" = {relative = [0.8, 1.2]}',
     "nominal value is 0, a relative variation would change nothing"),
    ('[parameters]\n"Plant.q.x" = {range = [0.0, 1.0]}',
     "Plant.q.x is a continuous output, not a settable parameter"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2]}\n'
     '"Plant.base.m*" = {relative = [0.8, 1.2]}', "Plant.base.mass is already varied by"),
    ('[fixed]\n"Disturbance.enabled" = 1',
     "fixed.'Disturbance.enabled' = 1: Disturbance.enabled is a Boolean"),
    ('[fixed]\n"Disturbance.gain" = "high"', "fixed.'Disturbance.gain' = 'high': "
                                             "Disturbance.gain is a Real"),
    ('[fixed]\n"Disturbance.gain" = [1, 2]', "fixed.'Disturbance.gain' = [1, 2]: must be a "
                                             "boolean, an integer, a finite number or a string"),
    ('[fixed]\n"Controller.G.*" = 1.0', "fixed.'Controller.G.*': a glob is allowed only in"),
    ('[fixed]\n"Plant.q.x" = 1.0', "fixed.'Plant.q.x': Plant.q.x is a continuous output"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2]}\n[fixed]\n"Plant.base.mass" = 1.0',
     "fixed.'Plant.base.mass': also varied by parameters.'Plant.base.mass'"),
    ('[designs]\nA = {"Controller.mode" = 3}', "designs.A.'Controller.mode' = 3: Controller.mode is a "
                                            "String"),
    ('[designs]\nA = {"Controller.nope" = "x"}', "designs.A.'Controller.nope': Controller has no "
                                              "variable 'nope'"),
    ('[designs]\n"two-words here" = {}', "designs.'two-words here': a design's name must be"),
    ('[designs]\n', "designs: empty"),
    ('[designs]\nA = 3', "designs.A = 3: must be a table"),
    ('[designs]\nA = {"Disturbance.enabled" = true}\n[fixed]\n"Disturbance.enabled" = false',
     "designs.A.'Disturbance.enabled': also set by [fixed]"),
    ('[designs]\nA = {"Plant.base.mass" = 90.0}\n[parameters]\n"Plant.base.mass" = {relative = '
     '[0.8, 1.2]}', "designs.A.'Plant.base.mass': also set by parameters.'Plant.base.mass'"),
    ('[signals]\ne = "Plant.q.* - Trajectory.q_des.* - Plant.q.*"\n'
     '[metrics]\nm = {function = "itae", signal = "e"}', "signals.e = 'Plant.q.* - Trajectory."
                                                          "q_des.* - Plant.q.*': must be"),
    ('[signals]\ne = "Plant.q0.*"\n[metrics]\nm = {function = "itae", signal = "e"}',
     "signals.e = 'Plant.q0.*': Plant.q0.*: q0.x is not an output"),
    ('[signals]\ne = "Plant.q.* - Controller.u.*"\n[metrics]\nm = {function = "itae", '
     'signal = "e"}', "the two sides do not pair up"),
    ('[signals]\ne = "Plant.q.[xyz] - Controller.u.force_*"\n[metrics]\nm = {function = "itae", '
     'signal = "e"}', "Plant.q.x is in 'm' but Controller.u.force_x in 'N'"),
    ('[signals]\ne = "Plant.nothing.*"\n[metrics]\nm = {function = "itae", signal = "e"}',
     "the pattern matches no variable of Plant"),
    ('[signals]\ne = 3\n[metrics]\nm = {function = "itae", signal = "e"}',
     "signals.e = 3: must be a string"),
    ('[signals]\ne = "Plant.q.*"\n[metrics]\nm = {function = "ise", signal = "e"}',
     "metrics.m.function = 'ise': must be one of itae, final_abs"),
    ('[signals]\ne = "Plant.q.*"\n[metrics]\nm = {function = "itae", signal = "f"}',
     "metrics.m.signal = 'f': not among [signals] (e)"),
    ('[signals]\ne = "Plant.q.*"\n[metrics]\nm = {function = "itae", signal = "e", window = 1.0}',
     "metrics.m.window: not used by function 'itae' (it takes no options)"),
    ('[signals]\ne = "Plant.q.*"\n[metrics]\nm = {function = "rms", signal = "e", window = -1.0}',
     "metrics.m.window = -1.0: must be > 0"),
    ('[signals]\ne = "Plant.q.*"\n[metrics]\nm = {signal = "e"}', "metrics.m.function: missing"),
    ('[signals]\ne = "Plant.q.*"\n[metrics]\n', "metrics: none"),
    ('[results]\nworst_by = ["itae.q"]', "results.worst_by = ['itae.q']: ['itae.q'] not among"),
    ('[results]\nscatter = ["final.q"]', "results.scatter = ['final.q']: ['final.q'] not among"),
    ('[results]\nworst_count = 0', "results.worst_count = 0: must be >= 1"),
    ('[results]\ncompare = [["base", "SMC"]]', "results.compare[0] = ['base', 'SMC']: must be "
                                               "two different designs among base"),
    ('[results]\ncompare = [["base"]]', "results.compare[0] = ['base']:"),
    ('[sweep]\nx = 1', "sweep: unknown section (allowed: campaign, designs, fixed, metrics"),
]


@pytest.mark.parametrize("body, expected", BAD_BODIES)
def test_validation_names_the_bad_key(tmp_path, ssp, body, expected):
    text = HEAD + body + ("" if "[metrics]" in body else TAIL)
    problems = problems_of(tmp_path, ssp, text)
    assert any(expected in p for p in problems), problems


BAD_HEADS = [
    ('stop = 0.25\nstep = 0.1\n', "campaign.stop = 0.25: must be a whole number"),
    ('stop = 0.001\nstep = 0.001\n', "campaign.stop = 0.001: must be a whole number (>= 2)"),
    ('stop = inf\n', "campaign.stop = inf: must be a finite number"),
    ('step = -1e-3\n', "campaign.step = -0.001: must be > 0"),
    ('seed = -1\n', "campaign.seed = -1: must be >= 0"),
    ('seed = true\n', "campaign.seed = True: must be an integer"),
    ('samples = 0\n', "campaign.samples = 0: must be >= 1"),
    ('samples = 1.5\n', "campaign.samples = 1.5: must be an integer"),
    ('timeout = 0\n', "campaign.timeout = 0: must be > 0"),
    ('timeout = "1 min"\n', "campaign.timeout = '1 min': must be a number"),
    ('variant = "nope"\n', "campaign.ssp / campaign.variant"),
    ('variant = 3\n', "campaign.variant = 3: must be a string"),
    ('horizon = 3\n', "campaign.horizon: unknown key (allowed: name, preset, samples, seed"),
    ('preset = "nowhere.at.all:X"\n', "campaign.preset = 'nowhere.at.all:X': not a registered "
     "preset (known: fsmc-vs-smc (study.campaign:FSMC_VS_SMC))"),
    ('preset = "this"\n', "campaign.preset = 'this': not a registered preset"),
    ('preset = "study.campaign"\n', "campaign.preset = 'study.campaign': not a registered"),
    ('preset = "study.campaign:WINDOW"\n', "'study.campaign:WINDOW': not a registered preset"),
]


@pytest.mark.parametrize("head, expected", BAD_HEADS)
def test_validation_of_the_campaign_table(tmp_path, ssp, head, expected):
    text = ("[campaign]\n" + ("samples = 2\n" if "samples" not in head else "") + head
            + '[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2]}' + TAIL)
    problems = problems_of(tmp_path, ssp, text)
    assert any(expected in p for p in problems), problems


@pytest.mark.parametrize("text, expected", [
    ("[campaign\n", "not valid TOML"),
    ('fixed = 3\n[campaign]\nsamples = 2\n', "fixed = 3: must be a table"),
    ('[campaign]\nsamples = 2\n[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2]}\n',
     "metrics: none"),
])
def test_validation_of_the_file(tmp_path, ssp, text, expected):
    assert any(expected in p for p in problems_of(tmp_path, ssp, text))


def test_missing_file_and_broken_ssp(tmp_path, ssp):
    with pytest.raises(CampaignError, match="no such campaign file"):
        definition.load(tmp_path / "nope.toml", ssp)
    broken = tmp_path / "broken.ssp"
    broken.write_bytes(b"not a zip archive")
    path = write_campaign(tmp_path, broken)
    with pytest.raises(CampaignError, match="broken.ssp: not a readable SSP archive"):
        definition.load(path)
    no_ssp = tmp_path / "no-ssp.toml"
    no_ssp.write_text(HEAD + TAIL)
    with pytest.raises(CampaignError, match="campaign.ssp: missing"):
        definition.load(no_ssp)


def test_all_problems_reported_together(tmp_path, ssp):
    problems = problems_of(tmp_path, ssp, HEAD + '[parameters]\n"Plant.a" = {relative = [1, 2]}\n'
                           '"Plant.base.mass" = {relative = [2, 1]}\n' + TAIL)
    assert len(problems) == 2, problems
    problems = problems_of(tmp_path, ssp, '[campaign]\nseed = -1\nsamples = 0\nhorizon = 1\n'
                           '[parameters]\n"Plant.base.mas" = {relative = [1, 2]}\n' + TAIL)
    assert len(problems) == 4, problems  # 3 of shape, then 1 against the SSP


def test_example_uses_the_study_preset():
    camp = definition.load(EXAMPLE)
    assert camp.designs == {"FSMC": {"Controller.mode": "FSMC"}, "SMC": {"Controller.mode": "SMC"}}
    assert camp.compare == (("FSMC", "SMC"),)
    assert [m.name for m in camp.metrics] == ["itae", "final_error", "peak_u", "rms_u", "tv_u",
                                              "hf_u"]
    units = camp.metric_units()
    assert units["itae.x"] == "m·s²" and units["itae.th2"] == "rad·s²"
    assert units["tv_u.tau2"] == "N.m/s" and units["hf_u.force_x"] == "1"
    itae = camp.metrics[0].signal
    assert itae.plus[7] == "Trajectory.q_des.th2" and itae.minus[7] == "Plant.q.th2"


def test_file_entries_override_the_preset(tmp_path, ssp):
    path = tmp_path / "p.toml"
    path.write_text('[campaign]\npreset = "study.campaign:FSMC_VS_SMC"\nstop = 0.2\n'
                    'step = 1e-3\n[designs]\nFSMC = {"Controller.mode" = "FSMC", '
                    '"Controller.G.x" = 1.0}\n[metrics]\npeak_u = {function = "peak_abs", '
                    'signal = "u", window = 0.05}\n')
    camp = definition.load(path, ssp)
    assert camp.designs["FSMC"] == {"Controller.mode": "FSMC", "Controller.G.x": 1.0}
    assert camp.designs["SMC"] == {"Controller.mode": "SMC"}
    assert {m.name: m.options for m in camp.metrics}["peak_u"] == {"window": 0.05}


def test_a_broken_preset_is_one_problem(tmp_path, ssp, monkeypatch):
    """A registered preset that fails on import, or holds a bad value: one problem each (the
    registry is monkeypatched: registering means an entry point in an installed package)."""
    from campaigns import schema
    (tmp_path / "brokenpreset.py").write_text('raise RuntimeError("boom")\n')
    (tmp_path / "badpreset.py").write_text('P = {"designs": {"A": {"Controller.mode": 3}}}\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(schema, "known_presets", lambda: {"broken": "brokenpreset:P",
                                                          "bad": "badpreset:P"})
    problems = problems_of(tmp_path, ssp, '[campaign]\npreset = "brokenpreset:P"\n' + TAIL)
    assert problems == ["campaign.preset = 'brokenpreset:P': cannot import brokenpreset: "
                        "RuntimeError: boom"]
    problems = problems_of(tmp_path, ssp, '[campaign]\npreset = "badpreset:P"\n' + TAIL)
    assert problems == ["designs.A.'Controller.mode' = 3: Controller.mode is a String"]


# -- sampling -------------------------------------------------------------------------------
def test_same_seed_same_samples(tmp_path, ssp):
    a = sampling.draw_samples(definition.load(write_campaign(tmp_path, ssp, seed=7, samples=5),
                                              ssp))
    b = sampling.draw_samples(definition.load(write_campaign(tmp_path, ssp, seed=7, samples=5,
                                                        name="b.toml"), ssp))
    c = sampling.draw_samples(definition.load(write_campaign(tmp_path, ssp, seed=8, samples=5,
                                                        name="c.toml"), ssp))
    pd.testing.assert_frame_equal(a, b)
    assert list(a["sample"]) == list(range(5))
    assert not np.allclose(a.drop(columns="sample"), c.drop(columns="sample"))
    assert a["Plant.base.mass"].between(0.8, 1.2).all()
    assert a["Plant.link3.I??"].between(0.7, 1.3).all()
    assert a["Disturbance.gain"].between(0.5, 3.0).all()


def test_grid_is_crossed_with_common_random_draws(tmp_path, ssp):
    extra = '"Disturbance.omega.tau1" = {values = [0.6, 1.2, 2.4]}'
    camp = definition.load(write_campaign(tmp_path, ssp, samples=2, extra=extra), ssp)
    table = sampling.draw_samples(camp)
    assert len(table) == camp.n_samples == 6
    assert list(table["Disturbance.omega.tau1"]) == [0.6, 0.6, 1.2, 1.2, 2.4, 2.4]
    masses = table["Plant.base.mass"].to_numpy()
    assert masses[0] == masses[2] == masses[4] and masses[1] == masses[3] == masses[5]
    params = sampling.overrides(camp, table.iloc[3].to_dict(), "SMC")
    assert params["Disturbance.omega.tau1"] == 1.2 and params["Controller.mode"] == "SMC"
    assert params["Plant.base.mass"] == pytest.approx(100.0 * masses[1])
    assert params["Plant.link3.Ixy"] == 0.0  # relative to a zero nominal stays zero
    assert {f"Controller.G.{c}" for c in ("x", "psi", "th3")} <= params.keys()
    with pytest.raises(CampaignError, match="sample 6: the campaign has samples 0..5"):
        sampling.sample_overrides(camp, 6, "SMC")
    with pytest.raises(CampaignError, match="design 'PID': the campaign's designs are FSMC, SMC"):
        sampling.sample_overrides(camp, 0, "PID")


def test_metrics_of_a_known_signal():
    """The generic functions on a signal with known answers (t in s, x in m)."""
    from campaigns.metrics import FUNCTIONS, Metric, Signal, compute_metrics
    t = np.linspace(0.0, 2.0, 2001)
    data = {"time": t, "A.a": 3.0 * np.ones_like(t), "A.b": np.sin(2 * np.pi * 50 * t),
            "B.a": np.ones_like(t), "B.b": np.zeros_like(t)}
    e = Signal("e", ("a", "b"), ("A.a", "A.b"), ("B.a", "B.b"), ("m", "m"))
    metrics = [Metric("itae", "itae", e), Metric("fin", "final_abs", e),
               Metric("rms", "rms", e, {"window": 1.0}),
               Metric("hf", "high_frequency_share", e, {"cutoff": 10.0})]
    got = compute_metrics(data, metrics)
    assert got["itae.a"] == pytest.approx(2.0 * 2.0 ** 2 / 2, rel=1e-12)  # ∫ 2 t dt over [0, 2]
    assert got["fin.a"] == 2.0 and got["fin.b"] == pytest.approx(0.0, abs=1e-12)
    assert got["rms.b"] == pytest.approx(np.sqrt(0.5), rel=1e-3)  # 50 Hz sine, sampled at 1 kHz
    assert got["hf.b"] == pytest.approx(1.0, abs=1e-4) and got["hf.a"] == 0.0
    assert [m.units for m in metrics[:1]] == [["m·s²", "m·s²"]]
    assert FUNCTIONS["total_variation_rate"].unit("N") == "N/s"


def _answer_of(a_values, b_values):
    from types import SimpleNamespace

    from campaigns.analysis import answer, answer_text
    camp = SimpleNamespace(name="toy", compare=(("FSMC", "SMC"),),
                           metric_columns=lambda: ["itae.x"],
                           metric_units=lambda: {"itae.x": "m·s²"})
    n = len(a_values)
    table = pd.DataFrame({"sample": list(range(n)) * 2 + [n],
                          "design": ["FSMC"] * n + ["SMC"] * n + ["FSMC"],
                          "status": ["ok"] * (2 * n) + ["failed"],
                          "itae.x": [*a_values, *b_values, 0.0]})  # the failed run is left out
    frame = answer(camp, table)
    return frame.iloc[0], answer_text(camp, frame)


def test_the_answer_is_the_paired_difference_with_its_spread_and_a_computed_verdict():
    row, said = _answer_of([1.0, 2.0, 3.0, 4.0], [2.0, 2.5, 4.0, 6.0])
    d = np.array([-1.0, -0.5, -1.0, -2.0])
    assert row["n"] == 4 and row["A_mean"] == 2.5 and row["B_mean"] == 3.625
    assert row["diff_mean"] == d.mean() and row["diff_std"] == pytest.approx(d.std(ddof=1))
    assert (row["diff_p5"], row["diff_p95"]) == tuple(np.percentile(d, (5, 95)))
    assert row["ratio"] == 2.5 / 3.625 and row["A_lower_share"] == 1.0
    assert row["verdict"] == "FSMC lower in every sample"
    assert said.splitlines() == [
        "campaign toy: FSMC against SMC, paired by sample (4 samples); difference d = FSMC - SMC: "
        "mean +- std [p5, p95]",
        f"  itae.x [m·s²]: FSMC 2.5, SMC 3.625; d = -1.12 +- {d.std(ddof=1):.2g} "
        f"[{np.percentile(d, 5):+.3g}, {np.percentile(d, 95):+.3g}], FSMC/SMC = 0.69; "
        "FSMC lower in every sample"]
    # one sample the other way round flips the verdict, and the sentence with it
    row, said = _answer_of([1.0, 2.0, 3.0, 7.0], [2.0, 2.5, 4.0, 6.0])
    assert row["verdict"] == "FSMC lower in 3 of 4 samples" and said.endswith(row["verdict"])
    assert _answer_of([3.0, 4.0], [1.0, 2.0])[0]["verdict"] == "SMC lower in every sample"
    assert _answer_of([1.0, 2.0], [1.0, 2.0])[0]["verdict"] == "equal in every sample"
    row, said = _answer_of([], [])
    assert row["verdict"] == "no paired samples" and row["n"] == 0
    assert said.endswith("itae.x [m·s²]: no paired samples")


def test_runs_whose_fmus_logged_are_grouped_by_their_message():
    from campaigns.analysis import logged
    table = pd.DataFrame({
        "sample": [0, 0, 1, 1, 2], "design": ["A", "B", "A", "B", "A"],
        "fmu_log": ["Plant: warning: t = 0.1 s: joint th2 = 0.3 rad", "",
                    "Plant: warning: t = 0.7 s: joint th2 = 0.25 rad", None,
                    "Plant: warning: t = 0.2 s: joint th3 = 0.3 rad"]})
    assert logged(table) == [
        "2 x Plant: warning: t = 0.1 s: joint th2 = 0.3 rad [sample/design 0/A, 1/A]",
        "1 x Plant: warning: t = 0.2 s: joint th3 = 0.3 rad [sample/design 2/A]"]
    assert logged(table.drop(columns="fmu_log")) == []  # rows stored before the column


# -- running, resuming ----------------------------------------------------------------------
def _cli(*args, env=None, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "campaigns", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})}, **kwargs)


def _rows(out: Path) -> dict:
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in (out / "rows").glob("s*.parquet")}


@pytest.mark.slow
def test_resume_after_kill(tmp_path, ssp):
    toml = write_campaign(tmp_path, ssp, samples=6, stop=0.4)
    camp = definition.load(toml, ssp)
    killed = tmp_path / "killed"
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    proc = _cli("run", toml, "--out", killed, "--jobs", "2", "--no-progress",
                start_new_session=True, env={"TMPDIR": str(scratch)})
    deadline = time.monotonic() + 60
    while len(_rows(killed)) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the campaign finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its worker processes, at any instant
    proc.wait()
    before = _rows(killed)
    assert 3 <= len(before) < 12
    assert not (killed / "summary.csv").exists()
    assert list(scratch.glob("campaign-worker-*"))  # the killed workers' files

    proc = _cli("run", toml, "--out", killed, "--jobs", "2", "--no-progress",
                env={"TMPDIR": str(scratch)})
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert not list(scratch.glob("campaign-worker-*"))  # swept, and its own removed
    assert f"{len(before)} already done, {12 - len(before)} to run" in err
    after = _rows(killed)
    assert len(after) == 12
    assert {k: after[k] for k in before} == before  # finished rows were not rewritten
    assert not list((killed / "rows").glob(".*"))

    fresh = tmp_path / "fresh"
    runner.run(camp, fresh, jobs=2, progress=False)
    a = pd.read_parquet(killed / "results.parquet")
    b = pd.read_parquet(fresh / "results.parquet")
    assert not a.duplicated(["sample", "design"]).any() and len(a) == 12
    assert (a["status"] == "ok").all()
    cols = ["sample", "design"] + [s.key for s in camp.specs] + camp.metric_columns()
    pd.testing.assert_frame_equal(a[cols], b[cols])
    summary = pd.read_csv(killed / "summary.csv")
    assert set(summary["metric"]) == set(camp.metric_columns())
    assert {"FSMC/SMC_mean", "FSMC_lower_share", "FSMC_equal_share"} <= set(summary.columns)
    pd.testing.assert_frame_equal(summary, pd.read_csv(fresh / "summary.csv"))
    for name in ("worst.csv", "box_itae.png", "scatter_Plant.base.mass.png"):
        assert (killed / name).is_file()
    # the campaign's answer: the comparison it was defined for, printed and beside summary.csv
    said = (killed / "answer.txt").read_text()
    assert said.startswith("campaign ") and "FSMC against SMC, paired by sample (6 samples)" in said
    assert said.rstrip().splitlines()[-1] in err
    answered = pd.read_csv(killed / "answer.csv")
    assert list(answered["metric"]) == camp.metric_columns() and (answered["n"] == 6).all()
    np.testing.assert_allclose(answered["ratio"], summary["FSMC/SMC_mean"], rtol=1e-12)

    # a third run computes nothing; another seed in the same folder is refused
    stats = runner.run(camp, killed, jobs=2, progress=False)
    assert stats["computed"] == 0 and _rows(killed) == after
    other = definition.load(write_campaign(tmp_path, ssp, seed=99, samples=6, stop=0.4,
                                       name="other.toml"), ssp)
    with pytest.raises(CampaignError, match="differs in: seed"):
        runner.run(other, killed, jobs=1, progress=False)

    # worst.csv gives the exact parameters; rerunning a sample reproduces its stored row
    worst = pd.read_csv(killed / "worst.csv")
    top = worst[(worst["ranked_by"] == "itae.th2") & (worst["design"] == "SMC")].iloc[0]
    assert json.loads(top["parameters"]) == sampling.sample_overrides(camp, int(top["sample"]),
                                                                      "SMC")
    from campaigns.cli import rerun
    again = rerun(camp, int(top["sample"]), ["SMC"])["SMC"]
    stored = a[(a["sample"] == top["sample"]) & (a["design"] == "SMC")].iloc[0]
    assert again["itae.th2"] == stored["itae.th2"] == top["value"]

    # ... and the other campaign may take the folder over when asked to
    stats = runner.run(other, killed, jobs=1, progress=False, if_changed="restart")
    assert stats["computed"] == 12 and len(_rows(killed)) == 12


@pytest.mark.slow
def test_dask_cluster_matches_local_pool(tmp_path, ssp):
    distributed = pytest.importorskip("dask.distributed")
    camp = definition.load(write_campaign(tmp_path, ssp, samples=3, stop=0.2), ssp)
    runner.run(camp, tmp_path / "local", jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        stats = runner.run(camp, tmp_path / "dask", scheduler=cluster.scheduler_address,
                              progress=False)
    assert stats["computed"] == 6
    a = pd.read_parquet(tmp_path / "local" / "results.parquet")
    b = pd.read_parquet(tmp_path / "dask" / "results.parquet")
    cols = ["sample", "design", "status"] + [s.key for s in camp.specs] + camp.metric_columns()
    pd.testing.assert_frame_equal(a[cols], b[cols])  # bit-identical, not merely close
    assert (a["status"] == "ok").all()


def test_failed_sample_is_a_row_not_a_crash(tmp_path, ssp):
    camp = definition.load(write_campaign(tmp_path, ssp, samples=1, stop=0.2,
                                      extra='"Plant.base.Ixx" = {range = [-2.0, -1.0]}'), ssp)
    row = worker.run_one(str(camp.ssp), camp.variant, sampling.sample_overrides(camp, 0, "FSMC"),
                         camp.stop, camp.step, camp.metrics)
    assert row["status"] == "failed" and "base.inertia" in row["error"], row
    assert np.isnan(row.get("itae.x", np.nan))


def test_one_runner_per_folder(tmp_path, ssp):
    import fcntl
    camp = definition.load(write_campaign(tmp_path, ssp, samples=1, stop=0.2), ssp)
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(CampaignError, match="another campaign runner"):
            runner.run(camp, out, jobs=1, progress=False)


# -- robustness: bad arguments, hangs, crashes, foreign files (child processes) -------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _errors(err: str) -> list[str]:
    assert "Traceback" not in err, err
    return [line for line in err.splitlines() if line.startswith("error:")]


@pytest.mark.parametrize("args, status, message", [
    (["--jobs", "-1"], 2, "argument --jobs: -1 must be > 0 (an integer)"),
    (["--jobs", "0"], 2, "argument --jobs: 0 must be > 0 (an integer)"),
    (["--jobs", "two"], 2, "argument --jobs: 'two' is not a number"),
    (["--timeout", "0"], 2, "argument --timeout: 0 must be > 0"),
    (["--timeout", "nan"], 2, "argument --timeout: nan must be > 0"),
    (["--if-changed", "merge"], 2, "argument --if-changed: invalid choice: 'merge'"),
    (["--scheduler", "tcp://127.0.0.1:{port}", "--connect-timeout", "2"], 1,
     "cannot reach the Dask scheduler 'tcp://127.0.0.1:{port}' within 2 s"),
    (["--scheduler", "nonsense://x", "--connect-timeout", "2"], 1,
     "cannot reach the Dask scheduler 'nonsense://x'"),
])
def test_bad_run_arguments_give_one_line(tmp_path, ssp, args, status, message):
    toml = write_campaign(tmp_path, ssp, samples=1, stop=0.2)
    out = tmp_path / "out"
    port = _free_port()
    args = [a.format(port=port) for a in args]
    proc = _cli("run", toml, "--out", out, "--no-progress", *args)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    errors = _errors(err)
    assert len(errors) == 1 and message.format(port=port) in errors[0], err
    if status == 2:
        assert not out.exists() and err.count("\n") == 1  # nothing else printed, nothing made
    else:
        assert not list((out / "rows").glob("*"))  # no run was stored


@pytest.mark.parametrize("case, status, message", [
    ("out-is-a-file", 1, "File exists"),
    ("unknown-design", 2, "design 'PID': the campaign's designs are FSMC, SMC"),
    ("bad-sample", 2, "sample 5: the campaign has samples 0..0"),
    ("bad-file", 2, "campaign.seed = -1: must be >= 0"),
    ("analyse-nothing", 2, "holds no campaign (no rows/ folder); run it first"),
])
def test_bad_commands_give_one_clear_error(tmp_path, ssp, case, status, message):
    toml = write_campaign(tmp_path, ssp, samples=1, stop=0.2)
    (tmp_path / "file").write_text("x")
    bad = write_campaign(tmp_path, ssp, samples=1, seed=-1, name="bad.toml")
    args = {"out-is-a-file": ["run", toml, "--out", tmp_path / "file"],
            "unknown-design": ["rerun", toml, "0", "--design", "PID", "--print"],
            "bad-sample": ["rerun", toml, "5", "--print"],
            "bad-file": ["check", bad],
            "analyse-nothing": ["analyse", toml, "--out", tmp_path / "empty"]}[case]
    proc = _cli(*args)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    assert any(message in line for line in err.splitlines()) and "Traceback" not in err, err


def _workers_of(pid: int) -> list[int]:
    """Worker processes (``-m campaigns.worker``) whose parent is ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
                cmd = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid and b"campaigns.worker" in cmd:
                found.append(int(entry.name))
    return found


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_killed_worker_fails_its_run_and_the_campaign_goes_on(tmp_path, ssp):
    toml = write_campaign(tmp_path, ssp, samples=3, stop=0.3)
    out = tmp_path / "out"
    proc = _cli("run", toml, "--out", out, "--jobs", "1", "--no-progress",
                env={"TMPDIR": str(tmp_path)})
    deadline, victims = time.monotonic() + 60, []
    while not victims and proc.poll() is None and time.monotonic() < deadline:
        victims = _workers_of(proc.pid)
        time.sleep(0.02)
    assert victims, "no worker process seen"
    os.kill(victims[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 6
    failed = table[table["status"] != "ok"]
    assert len(failed) == 1, table[["sample", "design", "status", "error"]]
    assert "WorkerDied: the worker process was killed by SIGKILL during the run" in \
        failed["error"].iloc[0]
    assert "1 of 6 runs failed" in err and "WorkerDied" in err
    assert not list(tmp_path.glob("campaign-worker-*"))  # every worker's files removed


@pytest.mark.parametrize("case, extra, head, message", [
    ("model error", '"Plant.base.Ixx" = {range = [-2.0, -1.0]}', "", "base.inertia"),
    ("timeout", "", "timeout = 0.05", "RunTimeout: no result after 0.05 s of wall time"),
    # hangs (a timeout) or is refused by the Plant, depending on the FMU; never runs on
    ("tiny max_step", '[fixed]\n"Plant.max_step" = 1e-300', "timeout = 20.0",
     r"RunTimeout|Plant"),
])
def test_every_run_failing_ends_with_a_summary(tmp_path, ssp, case, extra, head, message):
    toml = write_campaign(tmp_path, ssp, samples=1, stop=0.2, extra=extra, head=head)
    out = tmp_path / "out"
    tic = time.monotonic()
    proc = _cli("run", toml, "--out", out, "--jobs", "2", "--no-progress",
                env={"TMPDIR": str(tmp_path)})
    _, err = proc.communicate(timeout=180)
    assert time.monotonic() - tic < 120  # never a hang
    assert proc.returncode == 1, err
    assert _errors(err) == [f"error: all 2 runs failed (see the list above and "
                            f"{out / 'worst.csv'})"]
    assert "2 of 2 runs failed" in err and re.search(message, err), err
    summary = pd.read_csv(out / "summary.csv")
    assert (summary["FSMC_n"] == 0).all() and (summary["SMC_n"] == 0).all()
    assert (pd.read_csv(out / "answer.csv")["verdict"] == "no paired samples").all()
    worst = pd.read_csv(out / "worst.csv")
    assert list(worst["ranked_by"]) == ["failed", "failed"]
    assert worst["rerun"].str.contains("--design").all()
    assert len(_rows(out)) == 2 and not list(tmp_path.glob("campaign-worker-*"))


def test_foreign_and_corrupt_row_files_are_reported_not_fatal(tmp_path, ssp):
    toml = write_campaign(tmp_path, ssp, samples=1, stop=0.2)
    camp = definition.load(toml, ssp)
    out = tmp_path / "out"
    runner.run(camp, out, jobs=2, progress=False)
    rows = out / "rows"
    good = (rows / "s000000-FSMC.parquet").read_bytes()
    (rows / "notes.txt").write_text("mine")
    (rows / "sfoo.parquet").write_bytes(b"junk")
    (rows / "s000099-FSMC.parquet").write_bytes(good)    # a sample the campaign lacks
    (rows / "s000000-PID.parquet").write_bytes(good)     # a design it lacks
    (rows / "s000000-SMC.parquet").write_bytes(b"PAR1 truncated")  # corrupt row
    proc = _cli("run", toml, "--out", out, "--jobs", "1", "--no-progress")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    for name in ("notes.txt", "sfoo.parquet", "s000099-FSMC.parquet", "s000000-PID.parquet"):
        assert f"{name}: not a row of this campaign" in err and (rows / name).exists(), err
    assert "s000000-SMC.parquet: not a readable Parquet file" in err
    assert (rows / "s000000-SMC.parquet.corrupt").read_bytes() == b"PAR1 truncated"
    assert "1 already done, 1 to run" in err
    table = pd.read_csv(out / "results.csv")
    assert list(zip(table["sample"], table["design"], table["status"])) == [
        (0, "FSMC", "ok"), (0, "SMC", "ok")]

    # a readable row whose content is another run's is set aside too
    (rows / "s000000-SMC.parquet").write_bytes(good)
    result = analysis.analyse(camp, out)
    assert result["rows"] == 1 and (rows / "s000000-SMC.parquet.corrupt").exists()
    assert storage.finished_rows(out, camp).keys() == {(0, "FSMC")}


def test_engine_imports_no_robot_and_no_study():
    """The engine is generic: loading every module of it pulls in no robot, FMU or study code
    (a preset is imported only when a campaign file names one)."""
    code = ("import sys, campaigns.cli, campaigns.definition, campaigns.runner, "
            "campaigns.analysis, campaigns.worker\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('spacerobot', 'study', 'fmus', 'verification', 'tests')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "[]", out.stdout + out.stderr


def test_a_preset_that_is_not_registered_is_never_imported(tmp_path, ssp, capsys):
    """`preset = "this"` used to import the module `this` (and print the Zen of Python) before
    it was checked: only the registered presets are imported."""
    path = tmp_path / "c.toml"
    path.write_text('[campaign]\npreset = "this"\nstop = 0.2\n')
    with pytest.raises(CampaignError, match="not a registered preset"):
        definition.load(path, ssp)
    assert "Beautiful is better" not in capsys.readouterr().out


def test_a_campaign_too_large_to_hold_is_refused_with_its_size(tmp_path, ssp):
    path = tmp_path / "big.toml"
    path.write_text('[campaign]\nsamples = 1000000000\nstop = 0.2\n'
                    '[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2]}\n')
    with pytest.raises(CampaignError, match=r"= 1e\+09 runs, more than the 1e\+07"):
        definition.load(path, ssp)


def test_a_scheduler_that_is_not_dask_is_refused_within_the_timeout():
    """An HTTP server where the Dask scheduler should be: refused within the connect timeout
    (+ 2 s grace), not a hang."""
    import http.server
    import threading
    import time
    distributed = pytest.importorskip("dask.distributed")
    from campaigns.runner import RunError, connect
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        tic = time.monotonic()
        with pytest.raises(RunError, match="cannot reach the Dask scheduler"):
            connect(distributed.Client, f"tcp://127.0.0.1:{server.server_address[1]}", 2.0)
        assert time.monotonic() - tic < 10.0
    finally:
        server.shutdown()
