"""Robustness campaigns (campaigns): validation, seeding, resume after a kill, Dask = local.

Every campaign here is tiny (a few samples, 0.2-0.4 s horizons) so the file stays well under a
minute and a half on two cores, FMU build included.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from campaigns import engine as C

pytestmark = pytest.mark.fmu
ROOT = Path(__file__).resolve().parent.parent

TINY = """
[campaign]
name = "tiny"
ssp = "{ssp}"
variant = "fsmc-disturbance"
seed = {seed}
samples = {samples}
modes = ["FSMC", "SMC"]
stop = {stop}
step = 1e-3

[parameters]
"Plant.base.mass" = {{relative = [0.8, 1.2]}}
"Plant.link3.I??" = {{distribution = "normal", scale = "relative", std = 0.1, clip = [0.7, 1.3]}}
"Disturbance.gain" = {{distribution = "log-uniform", relative = [0.5, 3.0]}}
"Plant.q0.th2" = {{offset = [-0.05, 0.05]}}
"Controller.G.*" = {{distribution = "log-uniform", relative = [0.5, 2.0]}}
{extra}

[metrics]
window = 0.1

[results]
worst_by = ["itae.x", "itae.th2"]
worst_count = 2
"""


def write_campaign(folder: Path, ssp: Path, seed=1, samples=3, stop=0.3, extra="",
                   name="tiny.toml") -> Path:
    path = folder / name
    path.write_text(TINY.format(ssp=ssp.as_posix(), seed=seed, samples=samples, stop=stop,
                                extra=extra))
    return path


def problems_of(folder: Path, ssp: Path, text: str) -> list[str]:
    path = folder / "bad.toml"
    path.write_text(text)
    with pytest.raises(C.CampaignError) as info:
        C.load(path, ssp)
    return info.value.problems


HEAD = '[campaign]\nseed = 1\nsamples = 2\nstop = 0.2\nstep = 1e-3\n'


@pytest.mark.parametrize("body, expected", [
    ('[parameters]\n"Plant.base.mas" = {relative = [0.8, 1.2]}',
     "parameters.'Plant.base.mas': Plant has no variable 'base.mas'"),
    ('[parameters]\n"Robot.base.mass" = {relative = [0.8, 1.2]}',
     "parameters.'Robot.base.mass': no component 'Robot'"),
    ('[parameters]\n"Plant.nothing*" = {relative = [0.8, 1.2]}',
     "parameters.'Plant.nothing*': the pattern matches no variable of Plant"),
    ('[parameters]\n"Plant.base.mass" = {distribution = "gauss", relative = [0.8, 1.2]}',
     "parameters.'Plant.base.mass'.distribution = 'gauss': must be one of"),
    ('[parameters]\n"Plant.base.mass" = {relative = [1.2, 0.8]}',
     "parameters.'Plant.base.mass'.relative = [1.2, 0.8]: low must be < high"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8]}',
     "parameters.'Plant.base.mass'.relative = [0.8]: must be [low, high]"),
    ('[parameters]\n"Plant.q0.x" = {distribution = "log-uniform", offset = [-0.1, 0.1]}',
     "log-uniform needs low > 0"),
    ('[parameters]\n"Plant.base.mass" = {distribution = "normal", std = -1.0}',
     "parameters.'Plant.base.mass'.std = -1.0: normal needs a finite std > 0"),
    ('[parameters]\n"Plant.base.mass" = {relative = [0.8, 1.2], sigma = 3}',
     "parameters.'Plant.base.mass'.sigma: unknown key"),
    ('[parameters]\n"Plant.base.mass" = {values = []}',
     "parameters.'Plant.base.mass'.values = []: a grid needs a non-empty list"),
    ('[parameters]\n"Controller.mode" = {values = [1.0]}',
     "Controller.mode is a String; only Real parameters can vary"),
    ('[parameters]\n"Plant.base.Ixy" = {relative = [0.8, 1.2]}',
     "nominal value is 0, a relative variation would change nothing"),
    ('[parameters]\n"Plant.q.x" = {range = [0.0, 1.0]}',
     "Plant.q.x is a continuous output, not a settable parameter"),
    ('[fixed]\n"Controller.mode" = "SMC"', "the mode comes from campaign.modes"),
    ('[fixed]\n"Disturbance.enabled" = 1', "fixed.'Disturbance.enabled' = 1: "
                                          "Disturbance.enabled is a Boolean"),
    ('[metrics]\ncompute = ["itae", "ise"]', "metrics.compute = ['itae', 'ise']"),
    ('[results]\nworst_by = ["itae.q"]', "results.worst_by = ['itae.q']: ['itae.q'] not among"),
    ('[sweep]\nx = 1', "sweep: unknown section"),
])
def test_validation_names_the_bad_key(tmp_path, ssp, body, expected):
    problems = problems_of(tmp_path, ssp, HEAD + body)
    assert any(expected in p for p in problems), problems


@pytest.mark.parametrize("head, expected", [
    ('[campaign]\nseed = 1\nsamples = 2\nstop = 0.25\nstep = 0.1\n', "campaign.stop = 0.25"),
    ('[campaign]\nseed = -1\nsamples = 2\n', "campaign.seed = -1"),
    ('[campaign]\nsamples = 0\n', "campaign.samples = 0"),
    ('[campaign]\nsamples = 2\nmodes = ["PID"]\n', "campaign.modes = ['PID']"),
    ('[campaign]\nsamples = 2\nvariant = "nope"\n', "campaign.ssp / campaign.variant"),
    ('[campaign]\nsamples = 2\nhorizon = 3\n', "campaign.horizon: unknown key"),
])
def test_validation_of_the_campaign_table(tmp_path, ssp, head, expected):
    problems = problems_of(tmp_path, ssp, head + '[parameters]\n"Plant.base.mass" = '
                                                  '{relative = [0.8, 1.2]}')
    assert any(expected in p for p in problems), problems


def test_all_problems_reported_together(tmp_path, ssp):
    problems = problems_of(tmp_path, ssp, HEAD + '[parameters]\n"Plant.a" = {relative = [1, 2]}\n'
                           '"Plant.base.mass" = {relative = [2, 1]}\n')
    assert len(problems) == 2


def test_same_seed_same_samples(tmp_path, ssp):
    a = C.draw_samples(C.load(write_campaign(tmp_path, ssp, seed=7, samples=5), ssp))
    b = C.draw_samples(C.load(write_campaign(tmp_path, ssp, seed=7, samples=5, name="b.toml"),
                              ssp))
    c = C.draw_samples(C.load(write_campaign(tmp_path, ssp, seed=8, samples=5, name="c.toml"),
                              ssp))
    pd.testing.assert_frame_equal(a, b)
    assert list(a["sample"]) == list(range(5))
    assert not np.allclose(a.drop(columns="sample"), c.drop(columns="sample"))
    assert a["Plant.base.mass"].between(0.8, 1.2).all()
    assert a["Plant.link3.I??"].between(0.7, 1.3).all()
    assert a["Disturbance.gain"].between(0.5, 3.0).all()


def test_grid_is_crossed_with_common_random_draws(tmp_path, ssp):
    extra = '"Disturbance.omega.tau1" = {values = [0.6, 1.2, 2.4]}'
    camp = C.load(write_campaign(tmp_path, ssp, samples=2, extra=extra), ssp)
    table = C.draw_samples(camp)
    assert len(table) == camp.n_samples == 6
    assert list(table["Disturbance.omega.tau1"]) == [0.6, 0.6, 1.2, 1.2, 2.4, 2.4]
    masses = table["Plant.base.mass"].to_numpy()
    assert masses[0] == masses[2] == masses[4] and masses[1] == masses[3] == masses[5]
    params = C.overrides(camp, table.iloc[3].to_dict(), "SMC")
    assert params["Disturbance.omega.tau1"] == 1.2 and params["Controller.mode"] == "SMC"
    assert params["Plant.base.mass"] == pytest.approx(100.0 * masses[1])
    assert params["Plant.link3.Ixy"] == 0.0  # relative to a zero nominal stays zero
    assert {f"Controller.G.{c}" for c in C.COORDINATES} <= params.keys()


def _cli(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "campaigns", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _rows(out: Path) -> dict:
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in (out / "rows").glob("s*.parquet")}


@pytest.mark.slow
def test_resume_after_kill(tmp_path, ssp):
    toml = write_campaign(tmp_path, ssp, samples=6, stop=0.4)
    camp = C.load(toml, ssp)
    killed = tmp_path / "killed"
    proc = _cli("run", toml, "--out", killed, "--jobs", "2", "--no-progress",
                start_new_session=True)
    deadline = time.monotonic() + 60
    while len(_rows(killed)) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the campaign finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its pool workers, at any instant
    proc.wait()
    before = _rows(killed)
    assert 3 <= len(before) < 12
    assert not (killed / "summary.csv").exists()

    proc = _cli("run", toml, "--out", killed, "--jobs", "2", "--no-progress")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert f"{len(before)} already done, {12 - len(before)} to run" in err
    after = _rows(killed)
    assert len(after) == 12
    assert {k: after[k] for k in before} == before  # finished rows were not rewritten
    assert not list((killed / "rows").glob(".*"))

    fresh = tmp_path / "fresh"
    C.run(camp, fresh, jobs=2, progress=False)
    a = pd.read_parquet(killed / "results.parquet")
    b = pd.read_parquet(fresh / "results.parquet")
    assert not a.duplicated(["sample", "mode"]).any() and len(a) == 12
    assert (a["status"] == "ok").all()
    cols = ["sample", "mode"] + [s.key for s in camp.specs] + camp.metric_columns()
    pd.testing.assert_frame_equal(a[cols], b[cols])
    summary = pd.read_csv(killed / "summary.csv")
    assert set(summary["metric"]) == set(camp.metric_columns())
    pd.testing.assert_frame_equal(summary, pd.read_csv(fresh / "summary.csv"))
    for name in ("worst.csv", "box_itae.png", "scatter_Plant.base.mass.png"):
        assert (killed / name).is_file()

    # a third run computes nothing; another seed in the same folder is refused
    stats = C.run(camp, killed, jobs=2, progress=False)
    assert stats["computed"] == 0 and _rows(killed) == after
    other = C.load(write_campaign(tmp_path, ssp, seed=99, samples=6, stop=0.4,
                                  name="other.toml"), ssp)
    with pytest.raises(C.CampaignError, match="differs in: seed"):
        C.run(other, killed, jobs=1, progress=False)

    # worst.csv gives the exact parameters; rerunning a sample reproduces its stored row
    worst = pd.read_csv(killed / "worst.csv")
    top = worst[(worst["ranked_by"] == "itae.th2") & (worst["mode"] == "SMC")].iloc[0]
    assert json.loads(top["parameters"]) == C.sample_overrides(camp, int(top["sample"]), "SMC")
    again = C.rerun(camp, int(top["sample"]), ["SMC"])["SMC"]
    stored = a[(a["sample"] == top["sample"]) & (a["mode"] == "SMC")].iloc[0]
    assert again["itae.th2"] == stored["itae.th2"] == top["value"]

    # ... and the other campaign may take the folder over when asked to
    stats = C.run(other, killed, jobs=1, progress=False, if_changed="restart")
    assert stats["computed"] == 12 and len(_rows(killed)) == 12


@pytest.mark.slow
def test_dask_cluster_matches_local_pool(tmp_path, ssp):
    distributed = pytest.importorskip("dask.distributed")
    camp = C.load(write_campaign(tmp_path, ssp, samples=3, stop=0.2), ssp)
    C.run(camp, tmp_path / "local", jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        stats = C.run(camp, tmp_path / "dask", scheduler=cluster.scheduler_address,
                      progress=False)
    assert stats["computed"] == 6
    a = pd.read_parquet(tmp_path / "local" / "results.parquet")
    b = pd.read_parquet(tmp_path / "dask" / "results.parquet")
    cols = ["sample", "mode", "status"] + [s.key for s in camp.specs] + camp.metric_columns()
    pd.testing.assert_frame_equal(a[cols], b[cols])  # bit-identical, not merely close
    assert (a["status"] == "ok").all()


def test_failed_sample_is_a_row_not_a_crash(tmp_path, ssp):
    camp = C.load(write_campaign(tmp_path, ssp, samples=1, stop=0.2,
                                 extra='"Plant.base.Ixx" = {range = [-2.0, -1.0]}'), ssp)
    row = C.run_one(str(camp.ssp), camp.variant,
                    C.sample_overrides(camp, 0, "FSMC"), camp.stop, camp.step, camp.compute,
                    camp.window, camp.cutoff)
    assert row["status"] == "failed" and "base.inertia" in row["error"], row
    assert np.isnan(row.get("itae.x", np.nan))


def test_one_runner_per_folder(tmp_path, ssp):
    import fcntl
    camp = C.load(write_campaign(tmp_path, ssp, samples=1, stop=0.2), ssp)
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(C.CampaignError, match="another campaign runner"):
            C.run(camp, out, jobs=1, progress=False)
