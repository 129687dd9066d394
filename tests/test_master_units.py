"""Pieces of the master (``cosim``) alone, without any FMU: the errors' messages, the log
dispatcher, units and enumerations, libcosim's nanosecond clock, the recorders' per-row path,
the lazy re-exports. Each was left unchecked by the system-level tests (mutation run of
``make mutation SCOPE=master``, docs/testing.md), whose kill set this file is part of."""
from __future__ import annotations

import collections
import json
import math
import os
import signal
from types import SimpleNamespace

import numpy as np
import pytest

import cosim
from cosim import checks, execution, fmu, recorder, transfer
from cosim.algorithm import NanosecondClock, whole_ns
from cosim.execution import Interrupted, RecordingError
from cosim.fmu import FmiError, NonFiniteOutput, SimulationError


# -- errors ----------------------------------------------------------------------------------
def test_a_simulation_error_says_who_what_when_and_the_last_five_log_lines():
    log = [f"[Error] line {k}" for k in range(7)]
    e = SimulationError("Plant", "fmi2DoStep", 1.25, log, what="it broke")
    assert e.args == ("Plant", "fmi2DoStep", 1.25) and e.reason == "simulation"
    assert (e.component, e.function, e.time, e.what, e.notes) == ("Plant", "fmi2DoStep", 1.25,
                                                                  "it broke", [])
    assert e.messages == log and e.messages is not log
    assert e.headline() == "Plant: fmi2DoStep at t = 1.25 s: it broke"
    assert str(e) == ("Plant: fmi2DoStep at t = 1.25 s: it broke; FMU log:"
                      + "".join(f"\n    [Error] line {k}" for k in range(2, 7)))
    e.notes += ["closing failed", "twice"]
    assert e.headline().endswith("it broke; closing failed; twice")
    assert str(SimulationError("Ctl", "setup", None)) == ("Ctl: setup: ; FMU log:\n    (the FMU "
                                                          "logged nothing)")
    master = SimulationError(None, "plan", 0.123456789012, ["ignored"], what="no order")
    assert str(master) == master.headline() == "plan at t = 0.123456789 s: no order"
    bare = SimulationError(None, "x", 0.0)
    assert (bare.messages, bare.what) == ([], "")


@pytest.mark.parametrize("status, name", [(0, "OK"), (1, "Warning"), (2, "Discard"),
                                          (3, "Error"), (4, "Fatal"), (5, "Pending"), (6, "6"),
                                          (-1, "-1")])
def test_an_fmi_error_names_the_status_the_fmu_returned(status, name):
    e = FmiError("Plant", "fmi2DoStep", status, 0.5, ["[Error] m"])
    assert (e.status, e.time, e.messages, e.reason) == (status, 0.5, ["[Error] m"], "fmu")
    assert e.headline() == f"Plant: fmi2DoStep at t = 0.5 s returned fmi2{name}"
    assert str(e) == f"{e.headline()}; FMU log:\n    [Error] m"


def test_a_non_finite_output_names_the_variable_and_its_value():
    e = NonFiniteOutput("Plant", "q.x", math.inf, ["[OK] m"])
    assert (e.function, e.time, e.messages, e.reason) == ("fmi2GetReal", None, ["[OK] m"],
                                                          "non-finite output")
    assert e.headline() == "Plant: output q.x = inf is not finite (fmi2GetReal)"
    e.time = 2.0  # the loop fills the time in
    assert e.headline() == "Plant: output q.x = inf at t = 2 s is not finite (fmi2GetReal)"


def test_a_recording_error_is_the_masters_and_an_interruption_a_keyboard_interrupt():
    e = RecordingError(1.5, OSError(28, "No space left on device"))
    assert (e.component, e.function, e.time, e.reason) == (None, "record", 1.5, "recorder")
    assert str(e) == ("record at t = 1.5 s: writing the results failed: [Errno 28] No space left "
                      "on device")
    stop = Interrupted(2.0)
    assert isinstance(stop, KeyboardInterrupt) and stop.args == (2.0,)
    assert (stop.time, stop.signal, stop.reason, stop.component, stop.function, stop.notes) == (
        2.0, signal.SIGINT, "interrupted", None, "run", [])
    assert str(stop) == "interrupted by the user at t = 2 s"
    term = Interrupted(0.123456789012, signal.SIGTERM)
    term.notes += ["the recorder was closed", "twice"]
    assert str(term) == "stopped by SIGTERM at t = 0.123456789 s; the recorder was closed; twice"


# -- the FMU side ----------------------------------------------------------------------------
class _Logged:
    """What the dispatcher needs of an FmuInstance: its log, its journal, ``logged``."""

    logged = fmu.FmuInstance.logged

    def __init__(self, name, journal=None):
        self.name, self.log, self.journal = name, collections.deque(), journal


class _Journal(list):
    def add(self, *message):
        self.append(message)


def test_the_log_dispatcher_files_each_message_under_its_instance():
    journal = _Journal()
    instances = {0: _Logged("A"), 7: _Logged("B", journal)}
    logs = {k: v.log for k, v in instances.items()}
    saved = dict(fmu._LOGS)
    fmu._LOGS.clear()
    fmu._LOGS.update(instances)
    try:
        fmu._dispatch(7, None, 3, b"logStatusError", b"bad \xff byte")
        fmu._dispatch(7, None, 0, b"", None)
        fmu._dispatch(7, None, 5, b"", b"pending")
        fmu._dispatch(7, None, 6, b"", b"odd")
        fmu._dispatch(None, None, 1, b"", b"no environment")  # NULL componentEnvironment
        fmu._dispatch(99, None, 1, b"", b"freed instance")  # gone: dropped
    finally:
        fmu._LOGS.clear()
        fmu._LOGS.update(saved)
    assert list(logs[7]) == ["[Error] bad \ufffd byte", "[OK] ", "[Pending] pending", "[6] odd"]
    assert list(logs[0]) == ["[Warning] no environment"]
    # and each message, with its status and category, to the run's journal (cosim.fmulog)
    assert journal == [("B", 3, "logStatusError", "bad \ufffd byte"), ("B", 0, "", ""),
                       ("B", 5, "", "pending"), ("B", 6, "", "odd")]


def test_units_come_from_the_variable_or_its_declared_type():
    unit_of = fmu.unit_of
    assert unit_of(SimpleNamespace(unit="m", declaredType=SimpleNamespace(unit="s"))) == "m"
    assert unit_of(SimpleNamespace(unit=None, declaredType=SimpleNamespace(unit="N.m"))) == "N.m"
    assert unit_of(SimpleNamespace(unit=None, declaredType=SimpleNamespace(unit=None))) == ""
    assert unit_of(SimpleNamespace(unit="", declaredType=SimpleNamespace())) == ""
    assert unit_of(SimpleNamespace(unit=None, declaredType=None)) == ""


def test_an_enumeration_value_is_an_item_name_or_a_number():
    items = [SimpleNamespace(name="low", value="1"), SimpleNamespace(name="high", value="3")]
    var = SimpleNamespace(name="mode", declaredType=SimpleNamespace(items=items))
    assert fmu.enumeration_value(var, "high") == 3 and fmu.enumeration_value(var, "low") == 1
    assert fmu.enumeration_value(var, 2) == 2 and fmu.enumeration_value(var, 2.0) == 2
    with pytest.raises(ValueError, match=r"^mode: 'mid' is not an item of its enumeration "
                                         r"\(low, high\)$"):
        fmu.enumeration_value(var, "mid")
    for bare in (SimpleNamespace(name="e", declaredType=None),
                 SimpleNamespace(name="e", declaredType=SimpleNamespace(items=None))):
        with pytest.raises(ValueError, match=r"^e: '1' is not an item of its enumeration "
                                             r"\(none\)$"):
            fmu.enumeration_value(bare, "1")


def test_transfer_buffers_must_be_contiguous_float64():
    fmu._check_buffer(np.zeros(3))
    for bad in (np.zeros(6)[::2], np.zeros(3, dtype=np.float32), np.zeros(3, dtype=np.int32)):
        with pytest.raises(TypeError, match="buffer must be a contiguous float64 array"):
            fmu._check_buffer(bad)


# -- algorithm -------------------------------------------------------------------------------
def test_the_nanosecond_clock_counts_whole_nanoseconds():
    clock = NanosecondClock(0.5, 1e-3)
    assert (clock.start_ns, clock.step_ns) == (500_000_000, 1_000_000)
    assert clock.time(0) == 0.5 and clock.time(3) == 0.503
    assert clock.step_size(2) == 0.503 - 0.502
    assert NanosecondClock(0.0, 1e-9).step_ns == 1
    with pytest.raises(ValueError, match=r"^start = 1e-10 s is not a whole number"):
        NanosecondClock(1e-10, 1e-3)
    for step in (0.0, -1e-3):
        with pytest.raises(ValueError, match=f"^step = {step!r} s: must be at least 1 ns$"):
            NanosecondClock(0.0, step)


def test_whole_nanoseconds_are_checked_to_a_millionth_of_a_nanosecond():
    assert whole_ns(2.0, "t") == 2_000_000_000 and type(whole_ns(2.0, "t")) is int
    assert whole_ns(-3e-9, "t") == -3
    assert whole_ns(0.1 + 0.2, "t") == 300_000_000  # 0.30000000000000004 s: 6e-8 ns off
    assert whole_ns(1e-9 + 0.5e-15, "t") == 1  # 5e-7 ns off: within the 1e-6 ns floor
    with pytest.raises(ValueError, match=r"^start = 1\.5e-10 s is not a whole number of "
                                         r"nanoseconds, the time unit of the jacobi algorithm "
                                         r"\(as libcosim\)$"):
        whole_ns(1.5e-10, "start")
    with pytest.raises(ValueError, match="^step = "):
        whole_ns(1e-9 + 1.5e-15, "step")  # 1.5e-6 ns off one nanosecond
    # large counts: only the double's rounding passes (1e-12 of the count), not 0.4 ns off at
    # 0.1 s or at 20 s, which a tolerance of 1e-6 of the count let through
    assert whole_ns(20.0 + 1e-15, "t") == 20_000_000_000
    for seconds in (0.1000000004, 20.0000000004):
        with pytest.raises(ValueError, match="is not a whole number of nanoseconds"):
            whole_ns(seconds, "step")


# -- recorders -------------------------------------------------------------------------------
def test_the_memory_recorder_keeps_rows_given_one_by_one_or_in_blocks():
    r = cosim.MemoryRecorder()
    r.open(("a", "b"), ("m", ""))
    assert (r.columns, r.units, r.status) == (["a", "b"], ["m", ""], {})
    empty = r.result()
    assert list(empty) == ["time", "a", "b"] and all(v.shape == (0,) for v in empty.values())
    r.record(0.0, np.array([1.0, 2.0]))
    r.record_block(np.array([0.5, 1.0]), np.array([[3.0, 4.0], [5.0, 6.0]]))
    r.record(1.5, np.array([7.0, 8.0]))
    r.close({"complete": True})
    out = r.result()
    assert r.status == {"complete": True}
    assert out["time"].tolist() == [0.0, 0.5, 1.0, 1.5]
    assert (out["a"].tolist(), out["b"].tolist()) == ([1.0, 3.0, 5.0, 7.0], [2.0, 4.0, 6.0, 8.0])


def test_the_csv_recorder_writes_rows_given_one_by_one_in_blocks(tmp_path):
    assert recorder.CsvRecorder(tmp_path / "x.csv").block_rows == 4096
    r = recorder.CsvRecorder(tmp_path / "out" / "deeper" / "run.csv", block_rows=2)
    assert r._fd is None
    r.open(["q", "n"], ["rad", ""])
    r.record(0.0, np.array([0.1, 1.0]))
    assert r.partial.read_text() == "time [s],q [rad],n\n"  # the block is not full yet
    r.record(0.5, np.array([0.2, 2.0]))
    assert r.partial.read_text().count("\n") == 3 and r._rows == 2
    r.record(1.0, np.array([1 / 3, 3.0]))
    r.close({"complete": True})
    assert (tmp_path / "out" / "deeper" / "run.csv").read_text() == (
        "time [s],q [rad],n\n0,0.1,1\n0.5,0.2,2\n1,0.3333333333333333,3\n")
    assert json.loads(r.sidecar.read_text()) == {"complete": True, "rows": 3, "last_time": 1.0,
                                                 "csv": "run.csv"}
    assert r._fd is None and not r.partial.exists()


def _digits(text: str) -> int:
    """Significant digits of a number's text: ``"-0.00150"`` -> 2, ``"1e-05"`` -> 1."""
    mantissa = text.lower().split("e")[0].lstrip("-").replace(".", "")
    return max(1, len(mantissa.strip("0")))


def test_csv_text_is_the_shortest_text_that_reads_back_as_the_same_double():
    """Each number as Python's repr writes it (the shortest round-trip text), so the CSV holds
    every double exactly: subnormals, signed zero, the largest double, nan and the infinities."""
    values = np.array([[0.0, -0.0, 0.1, 1 / 3, 5e-324, 2.2250738585072014e-308, -1.7976931348623157e308,
                        123456789.0, 1e22, 1.5e-7],
                       [np.nan, np.inf, -np.inf, 1.0, -2.5, 0.30000000000000004, 1e16, 1e-5,
                        9007199254740993.0, 100.0]])
    text = recorder.csv_text(values).decode()
    rows = [line.split(",") for line in text.splitlines()]
    assert len(rows) == values.shape[1] and all(len(r) == 2 for r in rows)
    for (a, b), x, y in zip(rows, values[0], values[1]):
        for field, v in ((a, x), (b, y)):
            back = float(field)
            assert back == v or (np.isnan(v) and np.isnan(back))
            assert np.signbit(back) == np.signbit(v)
            if np.isfinite(v):  # as few significant digits as repr needs
                assert _digits(field) == _digits(repr(float(v))), (field, repr(float(v)))


def test_a_block_of_the_longest_fields_fits_the_csv_buffer():
    """CsvText formats into one buffer sized FIELD_BYTES per field: the longest texts Arrow
    writes for a double (25 characters, fixed notation of a small negative number with 17
    digits, and the smallest normal) fill a whole block without overflowing it, and read back."""
    worst = np.array([-1.2345678901234567e-6, -2.2250738585072014e-308, -1.2345678901234568e+21])
    columns = np.resize(worst, (7, 512))
    text = recorder.CsvText(7, 512)(columns)
    fields = bytes(text).decode().split()
    assert max(len(f) for line in fields for f in line.split(",")) == 25
    assert len(text) > 25 * columns.size  # the block is full of the longest texts
    back = np.array([[float(f) for f in line.split(",")] for line in fields]).T
    assert np.array_equal(back, columns)


def test_read_csv_refuses_a_field_that_is_not_a_number_naming_the_file(tmp_path):
    (tmp_path / "ok.csv").write_text("time [s],x [m],x [m]\n0,nan,-inf\n1,2,3\n")
    data = recorder.read_csv(tmp_path / "ok.csv")
    assert list(data) == ["time", "x"] and data["time"].dtype == np.float64
    empty = tmp_path / "empty.csv"
    empty.write_text("time [s],x [m]\n")
    assert [v.shape for v in recorder.read_csv(empty).values()] == [(0,), (0,)]
    for bad in ("0,\n", "0,abc\n", "0\n", "0,1,2\n"):
        (tmp_path / "bad.csv").write_text("time [s],x [m]\n" + bad)
        with pytest.raises(ValueError, match="bad.csv"):
            recorder.read_csv(tmp_path / "bad.csv")


def test_an_atomic_write_leaves_nothing_behind_when_it_fails(tmp_path):
    target = tmp_path / "status.json"
    assert recorder.atomic_write_text(target, "one") == target and target.read_text() == "one"
    blocked = tmp_path / "folder"
    blocked.mkdir()
    with pytest.raises(OSError):
        recorder.atomic_write_text(blocked, "two")  # a folder cannot be replaced by a file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder", "status.json"]
    assert list(blocked.iterdir()) == []
    assert not (tmp_path / f".folder.{os.getpid()}.tmp").exists()


def test_the_partial_file_is_not_inherited_by_child_processes(tmp_path):
    import fcntl
    r = recorder.CsvRecorder(tmp_path / "run.csv")
    r.open(["x"], [""])
    try:
        assert fcntl.fcntl(r._fd, fcntl.F_GETFD) & fcntl.FD_CLOEXEC
    finally:
        r.close({})


def test_a_failed_open_leaves_no_partial_file_behind(tmp_path):
    (tmp_path / "run.csv").mkdir()  # the previous result cannot be removed: not a file
    r = recorder.CsvRecorder(tmp_path / "run.csv")
    with pytest.raises(recorder.OutputError, match=r"^cannot write .*run\.csv\.partial: "):
        r.open(["x"], [""])
    assert r._fd is None and not r.partial.exists()


def test_a_block_cut_short_by_a_full_disk_is_cut_off_again(tmp_path, monkeypatch):
    r = recorder.CsvRecorder(tmp_path / "run.csv", block_rows=2)
    r.open(["x"], [""])
    r.record_block(np.array([0.0, 1.0]), np.array([[1.0], [2.0]]))
    whole = r.partial.stat().st_size
    real_write, calls = os.write, []

    def write(fd, data):  # half of the next block fits, then the disk is full
        calls.append(len(data))
        if len(calls) == 1:
            return real_write(fd, bytes(data[:len(data) // 2]))
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(recorder.os, "write", write)
    with pytest.raises(OSError) as info:
        r.record_block(np.array([2.0, 3.0]), np.array([[3.0], [4.0]]))
    monkeypatch.undo()
    assert info.value.errno == 28 and info.value.time == 3.0  # the row the master names
    assert r.partial.stat().st_size == whole and os.lseek(r._fd, 0, os.SEEK_CUR) == whole
    r.close({"complete": True})  # the failure was raised where it happened
    status = json.loads(r.sidecar.read_text())
    assert (status["complete"], status["rows"], status["last_time"]) == (False, 2, 1.0)
    assert status["recorder_error"] == "[Errno 28] No space left on device"
    assert r.path.read_text() == "time [s],x\n0,1\n1,2\n"  # whole rows only


def test_elements_are_named_with_their_namespace_prefix():
    import xml.etree.ElementTree as ET
    from cosim import ssd
    assert ssd._where("a.ssd", ET.Element(f"{ssd.SSD}Component", name="Plant")) == (
        "a.ssd: ssd:Component name='Plant'")
    assert ssd._where("a.ssv", ET.Element(f"{ssd.SSV}Real")) == "a.ssv: ssv:Real"
    assert ssd._where("a.ssd", ET.Element("Loose")) == "a.ssd: Loose"
    assert ssd._where("a.ssd", ET.Element("{urn:other}Thing")) == "a.ssd: Thing"


@pytest.mark.parametrize("start, stop, step, message", [
    (0.0, 1.0, math.nan, "step = nan: must be a finite number of seconds"),
    (0.0, 1.0, True, "step = True: must be a finite number of seconds"),
    (0.5, 0.8, 0.2, "stop - start = 0.30000000000000004 s is not a whole number of steps of "
                    "0.2 s"),
])
def test_run_arguments_are_refused_naming_the_argument(start, stop, step, message):
    with pytest.raises(ValueError) as info:
        execution.check_run_arguments(start, stop, step)
    assert str(info.value) == message


# -- parameter values against their variables' types (the gaps of the master's mutation run) --
_ITEMS = SimpleNamespace(items=[SimpleNamespace(name="low", value="1"),
                                SimpleNamespace(name="high", value="3")])


@pytest.mark.parametrize("kind, good, bad", [
    ("Real", [1.5, 2, -0.0], [True, "1.5", None]),
    ("Integer", [3, -7, 3.0], [3.5, True, "3"]),
    ("Boolean", [True, False, np.bool_(True)], [1, 0.0, "true"]),
    ("String", ["abc", ""], [1, 2.5, False]),
    ("Enumeration", ["high", 3, 1], [True, 2.5, None]),
    ("Binary", [], [b"\x00", 1, "x"]),  # a kind the master does not know: nothing fits
])
def test_a_value_given_without_an_ssv_type_must_fit_its_variable(kind, good, bad):
    var = SimpleNamespace(name="p", type=kind, declaredType=_ITEMS)
    for value in good:
        assert checks._value_problem(var, value, None) is None, value
    for value in bad:
        assert checks._value_problem(var, value, None) == (
            f"{value!r} ({type(value).__name__}) is not a value for {kind} variable p")


def test_an_ssv_element_type_must_be_the_variables_and_an_enumeration_item_must_exist():
    source = SimpleNamespace
    enum = SimpleNamespace(name="mode", type="Enumeration", declaredType=_ITEMS)
    assert checks._value_problem(enum, "high", source(type="Enumeration")) is None
    assert checks._value_problem(enum, 3, source(type="Integer")) is None  # by number
    assert checks._value_problem(enum, "mid", source(type="Enumeration")) == (
        "mode: 'mid' is not an item of its enumeration (low, high)")
    assert checks._value_problem(enum, True, source(type="Boolean")) == (
        "ssv:Boolean given for Enumeration variable mode")
    for kind, wrong in (("Real", "Integer"), ("Integer", "Real"), ("Boolean", "Integer"),
                        ("String", "Real"), ("Binary", "Real")):
        var = SimpleNamespace(name="v", type=kind)
        assert checks._value_problem(var, 1, source(type=wrong)) == (
            f"ssv:{wrong} given for {kind} variable v")
    real = SimpleNamespace(name="v", type="Real")
    assert checks._value_problem(real, True, source(type=None)) == (
        "True (bool) is not a value for Real variable v")  # no SSV type: checked by value


def test_inputs_gathered_from_three_separate_runs_of_outputs_land_in_order():
    outputs = np.arange(10.0)
    runs = [(0, 2), (4, 5), (7, 10)]
    buffer = np.full(6, np.nan)
    sent = []
    push = transfer._gather(outputs, runs, buffer, lambda: sent.append(buffer.copy()))
    push()
    assert sent[0].tolist() == [0.0, 1.0, 4.0, 7.0, 8.0, 9.0]
    outputs += 100.0  # the copies read the outputs at each call, not when prepared
    push()
    assert sent[1].tolist() == [100.0, 101.0, 104.0, 107.0, 108.0, 109.0]


@pytest.mark.parametrize("version, kinds, says", [
    ("1.0", "", "FMI 1.0 without co-simulation"),
    ("2.0", '<ModelExchange modelIdentifier="m"/>', "FMI 2.0 without co-simulation"),
])
def test_an_fmu_that_is_not_fmi2_co_simulation_is_refused_naming_the_file(tmp_path, version,
                                                                         kinds, says):
    import zipfile
    if version == "1.0":
        xml = ('<?xml version="1.0"?><fmiModelDescription fmiVersion="1.0" modelName="m" '
               'modelIdentifier="m" guid="{0}" numberOfContinuousStates="0" '
               'numberOfEventIndicators="0"><ModelVariables/></fmiModelDescription>')
    else:
        xml = ('<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" '
               f'guid="{{0}}">{kinds}<ModelVariables/><ModelStructure/></fmiModelDescription>')
    path = tmp_path / "m.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
    with pytest.raises(ValueError) as info:
        fmu.FmuInstance("M", path)
    assert str(info.value) == (f"{path}: {says}; the master runs FMI 2.0 co-simulation FMUs")


def test_read_csv_keeps_every_character_of_the_last_column_name(tmp_path):
    (tmp_path / "x.csv").write_text("time [s],boxX,lastX\n0,1,2\n")
    assert list(recorder.read_csv(tmp_path / "x.csv")) == ["time", "boxX", "lastX"]


def test_integer_feeds_enumeration_and_only_a_tunable_parameter_may_end_a_connection():
    from cosim.ssd import Connection

    def var(name, kind, causality, variability="continuous"):
        return SimpleNamespace(name=name, type=kind, causality=causality,
                               variability=variability, unit=None, declaredType=None)

    fmus = {"A": SimpleNamespace(units={}, variables={
                "n": var("n", "Integer", "output", "discrete"), "x": var("x", "Real", "output")}),
            "B": SimpleNamespace(units={}, variables={
                "e": var("e", "Enumeration", "input", "discrete"),
                "p": var("p", "Real", "parameter", "tunable"),
                "f": var("f", "Real", "parameter", "fixed"), "r": var("r", "Real", "input")})}
    connections = [Connection("A", "n", "B", "e"), Connection("A", "x", "B", "p"),
                   Connection("A", "x", "B", "f"), Connection("A", "n", "B", "r")]
    system = SimpleNamespace(components={}, connections=connections, units={})
    assert checks.check_against_models(system, fmus) == [
        "connection A.x -> B.f: B.f is a fixed parameter, which cannot change while the FMUs "
        "run; connect an input, or give the value in a parameter set",
        "connection A.n -> B.r: connects Integer to Real"]


def test_element_names_in_messages_carry_their_ssp_prefix():
    from cosim import ssd
    for ns, prefix in ((ssd.SSD, "ssd:"), (ssd.SSC, "ssc:"), (ssd.SSV, "ssv:"), (ssd.SSM, "ssm:")):
        assert ssd._qname(f"{ns}ParameterMapping") == f"{prefix}ParameterMapping"
    assert ssd._qname("{urn:other}Thing") == "{urn:other}Thing"


def test_an_ssp_rewritten_in_place_is_extracted_again(tmp_path):
    import zipfile
    from cosim import ssd
    path = tmp_path / "s.ssp"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("a.txt", "first")
    first = ssd._extract(path)
    assert (first / "a.txt").read_text() == "first" and ssd._extract(path) == first
    mtime = os.stat(path).st_mtime_ns
    with zipfile.ZipFile(path, "w") as z:  # a new archive under the same name and mtime
        z.writestr("a.txt", "second, longer")
    os.utime(path, ns=(mtime, mtime))
    again = ssd._extract(path)
    assert again != first and (again / "a.txt").read_text() == "second, longer"
    same_size = tmp_path / "t.ssp"
    for text, shift in (("one", 0), ("two", 10**9)):  # then the same size, a later mtime
        with zipfile.ZipFile(same_size, "w") as z:
            z.writestr("a.txt", text)
        stat = os.stat(same_size)
        os.utime(same_size, ns=(stat.st_atime_ns, stat.st_mtime_ns + shift))
        assert (ssd._extract(same_size) / "a.txt").read_text() == text


def test_a_block_that_cannot_be_written_at_close_is_raised_and_the_sidecar_says_so(
        tmp_path, monkeypatch):
    r = recorder.CsvRecorder(tmp_path / "run.csv", block_rows=4)
    r.open(["x"], ["m"])
    r.record(0.0, np.array([1.0]))
    real_write = os.write

    def full(fd, data):
        if fd == r._fd:
            raise OSError(28, "No space left on device")
        return real_write(fd, data)
    monkeypatch.setattr(recorder.os, "write", full)
    with pytest.raises(OSError, match="No space left on device"):
        r.close({"complete": True})  # the last, partial block is written here
    side = json.loads(r.sidecar.read_text())
    assert side == {"complete": False, "rows": 0, "last_time": None, "csv": "run.csv",
                    "recorder_error": "[Errno 28] No space left on device",
                    "reason": "recorder"}
    assert r.sidecar.read_text() == json.dumps(side, indent=2) + "\n"  # one key a line
    assert (tmp_path / "run.csv").read_text() == "time [s],x [m]\n"  # whole rows only


def test_an_unwritable_sidecar_keeps_the_rows_in_the_partial_file_and_says_so(tmp_path):
    r = recorder.CsvRecorder(tmp_path / "run.csv")
    r.open(["x"], [""])
    r.record(0.0, np.array([1.0]))
    r.sidecar.mkdir()  # a folder where the sidecar should go
    with pytest.raises(OSError) as info:
        r.close({"complete": True})
    assert info.value.errno is not None and str(info.value).startswith(f"[Errno {info.value.errno}] ")
    assert info.value.strerror == (
        f"the status sidecar {r.sidecar} could not be written ({os.strerror(info.value.errno)}); "
        f"the 1 rows so far stay in {r.partial}")
    assert r.partial.read_text() == "time [s],x\n0,1\n" and not r.path.exists()


def test_the_csv_is_created_with_mode_0644_under_the_usual_umask(tmp_path):
    old = os.umask(0o022)
    try:
        r = recorder.CsvRecorder(tmp_path / "run.csv")
        r.open(["x"], [""])
        r.close({"complete": True})
    finally:
        os.umask(old)
    assert (tmp_path / "run.csv").stat().st_mode & 0o777 == 0o644


# -- the prepared FMI calls, on a fake C library (statuses an FMU rarely returns) ----------------
class _FakeLibrary:
    """``FmuInstance.raw`` stand-in: each fmi2 function returns ``status`` and records its
    arguments (the component first)."""

    def __init__(self, status: int):
        self.status, self.calls = status, []

    def __call__(self, name):
        def function(*args):
            self.calls.append((name, args))
            return self.status
        return function


def _fake_instance(status: int):
    inst = fmu.FmuInstance.__new__(fmu.FmuInstance)  # no file: only what the calls use
    inst.name, inst.component, inst.time, inst.fatal = "F", 1234, 0.5, False
    inst.log = collections.deque(["[fmi2Error] F: something"], maxlen=5)
    inst.variables = {n: SimpleNamespace(name=n, valueReference=vr)
                      for n, vr in (("a", 7), ("b", 9))}
    inst.raw = _FakeLibrary(status)
    return inst


def _prepared(inst, which):
    values = np.zeros(2)
    return {"get strings": lambda: inst.string_getter(["a", "b"], [None, None], [0, 1]),
            "set strings": lambda: inst.string_setter(["a", "b"], [b"x", b"y"], [0, 1]),
            "get reals": lambda: inst.getter("Real", ["a", "b"], values),
            "set reals": lambda: inst.setter("Real", ["a", "b"], values),
            "set integers": lambda: inst.setter("Integer", ["a", "b"], values),
            "step": lambda: (lambda step: lambda: step(1.0, 0.25))(inst.stepper())}[which]()


CALLS = {"get strings": "fmi2GetString", "set strings": "fmi2SetString",
         "get reals": "fmi2GetReal", "set reals": "fmi2SetReal", "set integers": "fmi2SetInteger",
         "step": "fmi2DoStep"}


@pytest.mark.parametrize("which", list(CALLS))
@pytest.mark.parametrize("status", [0, 1])
def test_ok_and_warning_pass_every_prepared_call(which, status):
    inst = _fake_instance(status)
    _prepared(inst, which)()
    (name, args), = inst.raw.calls
    assert name == CALLS[which] and args[0].value == 1234 and not inst.fatal


@pytest.mark.parametrize("which", list(CALLS))
@pytest.mark.parametrize("status", [2, 3, 4])
def test_discard_error_and_fatal_stop_every_prepared_call_naming_it(which, status):
    inst = _fake_instance(status)
    call = _prepared(inst, which)
    with pytest.raises(FmiError) as info:
        call()
    e = info.value
    time = 1.0 if which == "step" else 0.5  # a step failed at its own start time
    assert (e.component, e.function, e.status, e.time) == ("F", CALLS[which], status, time)
    assert e.messages == ["[fmi2Error] F: something"] and inst.fatal == (status == 4)


def test_a_step_asks_for_no_state_rollback_and_strings_come_back_as_bytes():
    inst = _fake_instance(0)
    _prepared(inst, "step")()
    (_, (component, t, h, no_rollback)), = inst.raw.calls
    assert (t.value, h.value, no_rollback) == (1.0, 0.25, 1)  # fmi2True: no earlier state kept
    store = [None, None]
    inst.string_getter(["a", "b"], store, [1, 0])()  # NULL strings come back as b""
    assert store == [b"", b""]


def test_setup_experiment_states_the_stop_time_only_when_there_is_one():
    inst = _fake_instance(0)
    calls = []
    inst.call = lambda function, *args: calls.append((function, *args))
    inst.setup(0.5, None)
    assert inst.time == 0.5
    inst.setup(0.0, 3.0)
    assert calls == [("fmi2SetupExperiment", 0, 0.0, 0.5, False, 0.0),
                     ("fmi2EnterInitializationMode",),
                     ("fmi2SetupExperiment", 0, 0.0, 0.0, True, 3.0),
                     ("fmi2EnterInitializationMode",)]
