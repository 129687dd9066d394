"""What the FMUs log reaches the user (cosim.fmulog): printed as it comes, repeats counted, kept
in the run's status sidecar (first and last time), returned by ``cosim.simulate``; a run that
completed with warnings says so; ``--log`` / ``log=`` chooses the level and the categories,
which the pythonfmu FMUs honour (fmi2SetDebugLogging).

Three tiers: the counting on its own (no FMU), a mock that warns at every step (both loops of
the master), and a URDF robot whose joint leaves its limits (the Plant's own warning).
"""
from __future__ import annotations

import json
import re
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim import execution, kernel
from cosim.__main__ import main as cli
from cosim.fmulog import LogOptions, RunLog, log_options, message_key

ROOT = Path(__file__).resolve().parents[1]
H = 0.01


# -- the counting, on its own ------------------------------------------------------------------
def test_a_message_is_counted_under_its_text_with_its_numbers_replaced():
    assert message_key("t = 1.25 s: joint th2 = -3e-05 rad outside [0, 0.5]") == \
        "t = # s: joint th2 = # rad outside [#, #]"
    # a number inside a word is part of the name: two joints are two messages
    assert message_key("joint th1 = 2") != message_key("joint th2 = 2")
    assert message_key("value nan, inf and +7") == "value #, # and #"


def test_the_run_log_prints_each_message_once_and_counts_and_dates_the_repeats():
    printed, now = [], [0.0]
    log = RunLog(LogOptions(), lambda: now[0], printed.append)
    for k in range(5):
        now[0] = 0.1 * k
        log.add("Plant", 1, "logStatusWarning", f"Plant: t = {0.1 * k!r} s: q = {k} outside")
    log.add("Plant", 1, "logStatusWarning", "Plant: another one")
    log.add("Plant", 0, "logAll", "an OK message")  # below the level: neither kept nor printed
    assert printed == ["Plant: FMU warning at t = 0 s: t = 0.0 s: q = 0 outside",
                       "Plant: FMU warning at t = 0.4 s: another one"]
    status = log.status()
    assert status["warnings"] == 6 and status["errors"] == 0
    first = status["log"][0]
    assert first["count"] == 5 and first["first_time"] == 0.0 and first["last_time"] == 0.4
    assert first["message"].endswith("q = 0 outside") and first["last_message"].endswith("q = 4 outside")
    assert "last_message" not in status["log"][1]  # said once: one text
    assert log.summary() == ["Plant: FMU warning x 5 from t = 0 s to 0.4 s: t = 0.0 s: q = 0 "
                             "outside"]


@pytest.mark.parametrize("spec, shown", [
    ("info", ["ok", "warning", "error"]), ("warning", ["warning", "error"]),
    ("error", ["error"]), ("none", [])])
def test_the_level_chooses_what_is_printed_never_what_is_counted(spec, shown):
    printed = []
    log = RunLog(log_options(spec), print=printed.append)
    for status, name in ((0, "ok"), (1, "warning"), (3, "error")):
        log.add("F", status, "logAll", f"an {name} message")
    assert [line.split("FMU ")[1].split(":")[0] for line in printed] == shown
    assert log.status()["warnings"] == 1 and log.status()["errors"] == 1
    assert len(log.status()["log"]) == (3 if spec == "info" else 2)
    quiet = RunLog(LogOptions("info", console=False), print=printed.append)
    quiet.add("F", 0, "logAll", "an ok message")
    assert len(quiet.status()["log"]) == 1 and quiet.summary() == [] and len(printed) == len(shown)


def test_distinct_messages_beyond_the_bound_are_only_counted(monkeypatch):
    from cosim import fmulog
    monkeypatch.setattr(fmulog, "MAX_ENTRIES", 3)
    log = RunLog(LogOptions(console=False))
    for word in "abcde":
        log.add("F", 1, "logAll", f"warning {word}")
    assert len(log.status()["log"]) == 3 and log.status()["log_overflow"] == 2


@pytest.mark.parametrize("spec, message", [
    ("loud", "log level 'loud': must be one of info, warning, discard, error, fatal, none"),
    ("info:", "an empty category name"),
    (3, "give a level"),
    ({"level": "info", "colour": 1}, "unknown key(s) colour"),
])
def test_a_bad_log_option_is_refused_naming_it(spec, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        log_options(spec)


def test_log_options_read_level_and_categories():
    assert log_options(None) == LogOptions()
    assert log_options("info:logStatusWarning, logAll") == LogOptions(
        "info", ("logStatusWarning", "logAll"))
    assert log_options(":logAll") == LogOptions("warning", ("logAll",))
    assert log_options({"level": "error", "categories": ["logAll"]}) == LogOptions(
        "error", ("logAll",))


# -- a mock FMU that warns at every step --------------------------------------------------------
CHATTER = '''
class Chatter(Mock):
    """y = t; a warning at every step (its time in the text), an error once at t_error."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t_error = 1.0
        self.add(Real, "t_error", C.parameter, start=1.0)
        self.add(Real, "y", C.output, getter=lambda: self.t)

    def do_step(self, t, h):
        self.log(f"{self.instance_name}: t = {t!r} s: y = {self.t!r} is high", Fmi2Status.warning)
        if abs(t - self.t_error) < 1e-9:
            self.log(f"{self.instance_name}: something odd at t = {t!r}", Fmi2Status.error)
        self.t = t + h
        return True
'''


@pytest.fixture(scope="module")
def chatter(tmp_path_factory):
    from pythonfmu import FmuBuilder

    from master_mocks import COMMON
    out = tmp_path_factory.mktemp("chatter")
    script = out / "cosim_mock_chatter.py"
    script.write_text(textwrap.dedent(COMMON) + textwrap.dedent(CHATTER))
    path_before = list(sys.path)
    try:
        return Path(FmuBuilder.build_FMU(script, dest=out / "Chatter.fmu",
                                         needsExecutionTool=False))
    finally:
        sys.path[:] = path_before
        sys.modules.pop("cosim_mock_chatter", None)


@pytest.fixture(params=["compiled", "python"])
def master_loop(request, monkeypatch) -> str:
    if request.param == "compiled":
        if not kernel.AVAILABLE:
            pytest.skip("cosim._kernel was not built")
        monkeypatch.setattr(execution._RowBlock, "BLOCK_ROWS", 3)  # several blocks
    monkeypatch.setattr(cosim.CoSimulation, "loop", "auto" if request.param == "compiled"
                        else "python")
    return request.param


def _chatter_ssd(chatter, folder, t_error=0.05):
    from master_mocks import write_ssd
    return write_ssd(folder, {"Chat": chatter}, [], stop=0.2, step=H,
                     parameters={"Chat": {"t_error": t_error}})


@pytest.mark.fmu
def test_a_warning_at_every_step_is_printed_once_counted_and_dated(chatter, tmp_path, capsys,
                                                                     master_loop):
    out = tmp_path / "out"
    assert cli(["run", str(_chatter_ssd(chatter, tmp_path)), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    # as they came: the first warning, the error at 0.05 s; then the summary of the repeats
    assert lines[0] == "Chat: FMU warning at t = 0 s: t = 0.0 s: y = 0.0 is high"
    assert lines[1] == "Chat: FMU error at t = 0.05 s: something odd at t = 0.05"
    assert lines[2] == "Chat: FMU warning x 20 from t = 0 s to 0.19 s: t = 0.0 s: y = 0.0 is high"
    assert len(lines) == 3
    assert "completed with 20 warnings and 1 error logged by the FMUs" in captured.out
    side = json.loads((out / "SystemStructure.json").read_text())
    assert side["complete"] is True and side["warnings"] == 20 and side["errors"] == 1
    warning, error = side["log"]
    assert (warning["count"], warning["first_time"]) == (20, 0.0)
    assert warning["last_time"] == pytest.approx(0.19, abs=1e-12)  # the doStep from 0.19 s
    assert warning["last_message"] == "Chat: t = 0.19 s: y = 0.19 is high"
    assert (error["status"], error["count"], error["category"]) == ("error", 1, "logStatusError")
    assert error["first_time"] == pytest.approx(0.05, abs=1e-12)


@pytest.mark.fmu
def test_simulate_returns_the_log_with_the_result(chatter, tmp_path, capsys, master_loop):
    ssd = _chatter_ssd(chatter, tmp_path)
    r = cosim.simulate(ssd, log="none")
    assert capsys.readouterr().err == ""  # none printed ...
    assert r.warnings == 20 and r.status["complete"] is True  # ... all counted
    assert [(e["status"], e["count"]) for e in r.log] == [("warning", 20), ("error", 1)]
    np.testing.assert_allclose(r["Chat.y"], r["time"], rtol=0, atol=1e-15)  # the columns
    assert list(r) == ["time", "Chat.y"]


@pytest.mark.fmu
def test_the_fmus_log_only_the_categories_asked_for(chatter, tmp_path, capsys):
    r = cosim.simulate(_chatter_ssd(chatter, tmp_path), log="warning:logStatusError")
    # fmi2SetDebugLogging(logStatusError): the FMU's warnings are not even sent
    assert r.warnings == 0 and r.status["errors"] == 1
    assert capsys.readouterr().err.splitlines() == [
        "Chat: FMU error at t = 0.05 s: something odd at t = 0.05"]


@pytest.mark.fmu
def test_a_category_no_fmu_declares_is_refused_with_the_nearest(chatter, tmp_path, capsys):
    with pytest.raises(ValueError, match=r"log category 'logStatusWarnings': no FMU declares "
                                         r"it; nearest: logStatusWarning"):
        cosim.simulate(_chatter_ssd(chatter, tmp_path), log=":logStatusWarnings")
    assert cli(["run", str(_chatter_ssd(chatter, tmp_path)), "--out", str(tmp_path / "o"),
                "--log", "info:logNope"]) == 2
    assert "error: log category 'logNope': no FMU declares it" in capsys.readouterr().err


# -- a URDF robot whose joint leaves its limits ----------------------------------------------------
@pytest.fixture(scope="module")
def tight_arm(tmp_path_factory):
    """The paper's arm as URDF with every joint's upper limit at 0.2 rad (they start at 10 deg
    = 0.1745 rad and are driven to 40, 60, -30 deg), FMUs built with fmus.build."""
    from fmus import build
    folder = tmp_path_factory.mktemp("tight_arm")
    data = ROOT / "spacerobot" / "data"
    (folder / "paper_arm.toml").write_text((data / "paper_arm.toml").read_text())
    urdf = (data / "paper_arm.urdf").read_text()
    assert urdf.count('upper="3.141592653589793"') == 3
    (folder / "paper_arm.urdf").write_text(urdf.replace('upper="3.141592653589793"',
                                                        'upper="0.2"'))
    build.main(["--out", str(folder / "fmus"), "--robot", str(folder / "paper_arm.toml")])
    return folder / "fmus" / "SpaceRobot.ssp"


LIMIT = re.compile(r"Plant: FMU warning at t = 0 s: t = 0\.001 s: joint (th\d) = [0-9.e-]+ rad "
                   r"is outside its limits \[.*0\.2\)?\]")


@pytest.mark.fmu
def test_a_joint_leaving_its_limits_is_on_the_console_in_the_sidecar_and_in_the_result(
        tight_arm, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli(["run", str(tight_arm), "--variant", "fsmc-nominal", "--stop", "0.05",
                "--out", str(out)]) == 0
    captured = capsys.readouterr()
    joints = [LIMIT.fullmatch(line).group(1) for line in captured.err.splitlines()]
    assert joints == ["th2", "th3"], captured.err
    assert "completed with 2 warnings logged by the FMUs (listed in fsmc-nominal.json)" \
        in captured.out
    side = json.loads((out / "fsmc-nominal.json").read_text())
    assert side["complete"] is True and side["warnings"] == 2
    assert [e["message"].split(" = ")[1].split()[-1] for e in side["log"]] == ["th2", "th3"]
    assert all(e["first_time"] == 0.0 and e["component"] == "Plant" for e in side["log"])
    r = cosim.simulate(tight_arm, variant="fsmc-nominal", stop=0.05, log="none")
    assert r.warnings == 2 and [e["message"] for e in r.log] == [e["message"] for e in side["log"]]
    # the Plant honours fmi2SetDebugLogging: with only its error category, no warning is sent
    quiet = cosim.simulate(tight_arm, variant="fsmc-nominal", stop=0.05,
                           log="warning:logStatusError")
    assert quiet.warnings == 0 and quiet.log == []
    np.testing.assert_array_equal(quiet["Plant.q.th2"], r["Plant.q.th2"])  # same numbers


def test_a_block_logs_in_the_category_of_its_status_and_only_in_declared_ones():
    from pythonfmu import Fmi2Causality
    from pythonfmu.enums import Fmi2Status

    from fmus.common.slave import LOG_CATEGORIES, ArraySlave

    class Tiny(ArraySlave):
        def declare(self):
            self.add_real("y", Fmi2Causality.output, "", "an output")

    block = Tiny(instance_name="tiny")
    block.log("a warning", Fmi2Status.warning)
    block.log("an error", Fmi2Status.error)
    assert [(m.category, m.msg) for m in block.log_queue] == [
        ("logStatusWarning", "a warning"), ("logStatusError", "an error")]
    assert set(LOG_CATEGORIES) >= {"logStatusWarning", "logStatusError", "logAll"}
    with pytest.raises(ValueError, match="log category 'logLimits' is not declared by Tiny"):
        block.log("outside", Fmi2Status.warning, "logLimits")


@pytest.mark.fmu
def test_a_campaign_run_keeps_what_its_fmus_logged_in_its_row(tight_arm, capsys):
    from campaigns.worker import run_one
    row = run_one(str(tight_arm), "fsmc-nominal", {"Controller.mode": "SMC"}, 0.02, 1e-3, [])
    assert row["status"] == "ok" and row["warnings"] == 2
    assert [line.split(": joint ")[1].split()[0] for line in row["fmu_log"].splitlines()] == \
        ["th2", "th3"]
    assert capsys.readouterr().err == ""  # the worker prints nothing; analyse groups them
