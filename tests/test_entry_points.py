"""Smoke tests of the command-line entry points behind make run / make bench (no timing asserted)."""
import json

import pytest

from spacerobot.variants import PAPER_VARIANTS
from study import run as study
from verification import bench

pytestmark = [pytest.mark.fmu, pytest.mark.slow]


def test_study_main_writes_every_output(ssp, tmp_path):
    assert study.main(["--ssp", str(ssp), "--out", str(tmp_path), "--stop", "0.2",
                       "--window", "0.1", "--no-progress"]) == 0
    for name in ["itae.csv", "itae.md", "steady_state.md", "chattering.md", "report.md",
                 "fig3c_fuzzy_map.png", "fig7_tracking.png", "fig11_fsmc_vs_smc.png"]:
        assert (tmp_path / name).stat().st_size > 0, name
    assert [line.split(",")[0] for line in
            (tmp_path / "itae.csv").read_text().splitlines()[1:]] == list(PAPER_VARIANTS)


def test_bench_main_writes_its_json(ssp, tmp_path):
    out = tmp_path / "bench.json"
    assert bench.main(["--ssp", str(ssp), "--out", str(out), "--stop", "0.05", "--repeat", "1",
                       "--quick"]) == 0
    result = json.loads(out.read_text())
    assert {"floor_s", "master_s", "libcosim_s", "breakdown", "per_call"} <= set(result)
    assert result["floor_s"] > 0 and result["master_s"] > 0
