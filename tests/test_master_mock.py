"""The master on its own: tiny mock FMUs (tests/master_mocks.py), no robot.

Proves, for both algorithms: the feedthrough order (a gain's output seen in the same step by
Gauss-Seidel), no hidden delay in Gauss-Seidel against the one-step delay of Jacobi, algebraic
loops refused by Gauss-Seidel and broken by Jacobi's delay, faults reported with the FMU, the
variable and the time (rows kept), every variable type across a connection, units compared,
and that an output nobody records or connects is never read.
"""
from __future__ import annotations

import json
import os
import re
import signal

import numpy as np
import pytest

import cosim
from cosim import execution, kernel
from cosim.__main__ import main as cli
from cosim.recorder import read_csv
from master_mocks import build_mocks, write_ssd

pytestmark = pytest.mark.fmu
H = 0.01  # the mocks' step (s), a whole number of ns for Jacobi


@pytest.fixture(autouse=True, params=["compiled", "python"])
def master_loop(request, monkeypatch) -> str:
    """Every test twice: the master's compiled loop (``cosim.kernel``) in blocks of 3 steps, so
    the mocks' 20 steps make several blocks and a partial last one, and its Python loop."""
    if request.param == "compiled":
        if not kernel.AVAILABLE:
            pytest.skip("cosim._kernel was not built (no C compiler when the package was installed)")
        monkeypatch.setattr(execution._RowBlock, "BLOCK_ROWS", 3)
    monkeypatch.setattr(cosim.CoSimulation, "loop", "auto" if request.param == "compiled"
                        else "python")
    return request.param


@pytest.fixture(scope="session")
def mocks(tmp_path_factory):
    """``{name: .fmu path}`` of every mock, built once per session."""
    return build_mocks(tmp_path_factory.mktemp("mocks"))


def chain(mocks, folder, k=2.0):
    """Ramp -> Gain (k, direct feedthrough) -> Integrator."""
    return write_ssd(folder, {"Int": mocks["Integrator"], "Gain": mocks["Gain"],
                              "Ramp": mocks["Ramp"]},
                     ["Ramp.y -> Gain.u", "Gain.y -> Int.u"], stop=0.2, step=H,
                     parameters={"Gain": {"k": k}, "Ramp": {"a": 0.5, "b": 3.0}})


def test_gauss_seidel_orders_by_feedthrough_and_has_no_hidden_delay(mocks, tmp_path):
    ssd = chain(mocks, tmp_path)
    sim = cosim.CoSimulation(cosim.read_system_description(ssd))
    # the file lists Int first; the order puts every feedthrough source first
    assert sim.order.index("Ramp") < sim.order.index("Gain")
    r = cosim.simulate(ssd)
    np.testing.assert_array_equal(r["time"], np.arange(21) * H)  # t_n = t0 + n h
    # the ramp's own clock is t_n + h (1 ulp from t_n+1 at most)
    np.testing.assert_allclose(r["Ramp.y"], 0.5 + 3.0 * r["time"], rtol=0, atol=4e-16)
    # the gain's output at t_n is k times its input at t_n: seen in the same step
    np.testing.assert_array_equal(r["Gain.y"], 2.0 * r["Ramp.y"])
    # the integrator (no feedthrough) integrates over [t_n, t_n+1] the gain's output of t_n
    np.testing.assert_array_equal(r["Int.x"][1:], r["Int.x"][:-1] + H * r["Gain.y"][:-1])


def test_jacobi_delays_every_connection_by_one_step(mocks, tmp_path):
    r = cosim.simulate(chain(mocks, tmp_path), algorithm="jacobi")
    np.testing.assert_array_equal(r["time"], np.arange(21) * round(H * 1e9) / 1e9)
    np.testing.assert_allclose(r["Ramp.y"], 0.5 + 3.0 * r["time"], rtol=0, atol=4e-16)
    # at t0 the Initialization Mode rounds have propagated the inputs; from then on the gain
    # shows k times the ramp of the previous communication point
    assert r["Gain.y"][0] == 2.0 * r["Ramp.y"][0]
    np.testing.assert_array_equal(r["Gain.y"][1:], 2.0 * r["Ramp.y"][:-1])
    # the step passed to fmi2DoStep is t_n+1 - t_n (libcosim's to_double_duration), not h
    steps = np.diff(r["time"])
    assert not np.all(steps == H)
    np.testing.assert_array_equal(r["Int.x"][1:], r["Int.x"][:-1] + steps * r["Gain.y"][:-1])
    assert not np.array_equal(r["Gain.y"], cosim.simulate(chain(mocks, tmp_path))["Gain.y"])


def loop(mocks, folder):
    """Two gains feeding each other: A.y = 0.5 B.y + 1, B.y = 0.5 A.y (fixed point 4/3, 2/3)."""
    return write_ssd(folder, {"A": mocks["Gain"], "B": mocks["Gain"]},
                     ["A.y -> B.u", "B.y -> A.u"], stop=0.5, step=H,
                     parameters={"A": {"k": 0.5, "bias": 1.0}, "B": {"k": 0.5}})


def test_an_algebraic_loop_is_refused_by_gauss_seidel_and_delayed_by_jacobi(mocks, tmp_path):
    system = cosim.read_system_description(loop(mocks, tmp_path))
    loop_message = r"algebraic loop: direct feedthrough around (A -> B -> A|B -> A -> B)"
    with pytest.raises(cosim.SystemDescriptionError, match=loop_message):
        cosim.CoSimulation(system)
    assert cli(["run", str(tmp_path / "SystemStructure.ssd"), "--out",
                str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out" / "SystemStructure.csv").exists()
    r = cosim.CoSimulation(system, algorithm="jacobi").run(
        recorder=cosim.MemoryRecorder()).result()
    a, b = r["A.y"], r["B.y"]
    # two Initialization Mode rounds from u = 0: A.y = 1, then B.y = 0.5, then A.y = 1.25
    assert (a[0], b[0]) == (1.25, 0.5)
    np.testing.assert_array_equal(a[1:], 0.5 * b[:-1] + 1.0)
    np.testing.assert_array_equal(b[1:], 0.5 * a[:-1])
    assert abs(a[-1] - 4 / 3) < 1e-12 and abs(b[-1] - 2 / 3) < 1e-12  # 0.5^50 ~ 1e-15


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("mode, function, status, log", [
    (1, "fmi2DoStep", "fmi2Discard", "[Error] refusing the step from t = 0.05 s"),
    (2, "fmi2DoStep", "fmi2Fatal", "Fatal py exception"),  # pythonfmu: an exception is Fatal
    (3, "fmi2GetReal", None, None),
])
def test_a_fault_names_the_fmu_the_variable_and_the_time_and_keeps_the_rows(
        mocks, tmp_path, capsys, algorithm, mode, function, status, log):
    ssd = write_ssd(tmp_path, {"Fault": mocks["Fault"], "Gain": mocks["Gain"]},
                    ["Fault.y -> Gain.u"], stop=0.2, step=H,
                    parameters={"Fault": {"t_fail": 0.05, "mode": mode}})
    out = tmp_path / "out"
    assert cli(["run", str(ssd), "--out", str(out), "--algorithm", algorithm]) == 1
    err = capsys.readouterr().err
    lines = err.splitlines()
    first = next(line for line in lines if line.startswith("simulation failed"))
    if mode == 1:  # the FMU's error was printed when it came, before the failure's report
        assert lines[0] == ("Fault: FMU error at t = 0.05 s: refusing the step from "
                            "t = 0.05 s: t_fail = 0.05 s")
    if mode == 3:  # the NaN is blamed on the FMU whose output it is, not on the Gain it feeds
        assert first == ("simulation failed: Fault: output y = nan at t = 0.05 s is not finite "
                         "(fmi2GetReal); FMU log:")
    else:
        assert first == f"simulation failed: Fault: {function} at t = 0.05 s returned {status}; " \
                        "FMU log:"
        assert log in err
    sidecar = json.loads((out / "SystemStructure.json").read_text())
    assert sidecar["complete"] is False and sidecar["failed_component"] == "Fault"
    assert sidecar["function"] == function and sidecar["time"] == pytest.approx(0.05, abs=1e-12)
    assert sidecar["errors"] == (mode != 3) and sidecar["warnings"] == 0
    data = read_csv(out / "SystemStructure.csv")
    # rows of every communication point reached: 0 .. 0.05 s (the failing step's start), or
    # 0 .. 0.04 s when the output read at 0.05 s is the bad one
    last = 0.05 if mode != 3 else 0.04
    np.testing.assert_allclose(data["time"], np.arange(round(last / H) + 1) * H, atol=1e-15)
    assert sidecar["rows"] == len(data["time"]) and np.isfinite(data["Fault.y"]).all()
    assert sidecar["last_time"] == pytest.approx(last, abs=1e-12)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_every_variable_type_crosses_a_connection(mocks, tmp_path, algorithm):
    ssd = write_ssd(tmp_path, {"Counter": mocks["Counter"], "Sink": mocks["Sink"]},
                    ["Counter.n -> Sink.n", "Counter.odd -> Sink.odd",
                     "Counter.label -> Sink.label"], stop=0.1, step=H,
                    parameters={"Counter": {"by": 7, "prefix": "step ", "invert": True}})
    system = cosim.read_system_description(ssd)
    assert system.components["Counter"].parameters == {"by": 7, "prefix": "step ",
                                                       "invert": True}
    sim = cosim.CoSimulation(system, algorithm=algorithm)
    # numbers are recorded (Integer and Boolean as numbers); String outputs are connected only
    assert sim.record_columns == ["Counter.scaled", "Counter.n", "Counter.odd", "Sink.n_seen",
                                  "Sink.label_length", "Sink.odd_seen"]
    r = sim.run(recorder=cosim.MemoryRecorder()).result()
    n = np.arange(11)
    np.testing.assert_array_equal(r["Counter.n"], n)
    np.testing.assert_array_equal(r["Counter.scaled"], 7.0 * n)      # Integer parameter
    np.testing.assert_array_equal(r["Counter.odd"], (n % 2 == 0))    # Boolean parameter
    seen = n if algorithm == "gauss-seidel" else np.maximum(n - 1, 0)
    np.testing.assert_array_equal(r["Sink.n_seen"], seen)
    np.testing.assert_array_equal(r["Sink.odd_seen"], seen % 2 == 0)
    # String parameter and String connection: len("step " + str(n))
    np.testing.assert_array_equal(r["Sink.label_length"], [len(f"step {k}") for k in seen])
    assert sim.strings == [b"step 10"]  # the label read at the last communication point
    with pytest.raises(cosim.SystemDescriptionError, match="'Counter.label' is a String output"):
        cosim.CoSimulation(system, record=["Counter.label"])


def test_an_output_nobody_records_or_connects_is_never_read(mocks, tmp_path):
    ssd = write_ssd(tmp_path, {"Probe": mocks["Probe"]}, [], stop=0.1, step=H)
    system = cosim.read_system_description(ssd)
    lazy = cosim.CoSimulation(system, record=["Probe.reads"]).run(
        recorder=cosim.MemoryRecorder()).result()
    np.testing.assert_array_equal(lazy["Probe.reads"], 0)
    every = cosim.simulate(ssd)
    np.testing.assert_array_equal(every["Probe.cost"], np.arange(1, 12))  # once per row


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_inputs_from_scattered_and_shared_outputs_arrive_where_they_are_connected(
        mocks, tmp_path, algorithm):
    # The Mixer's three inputs come from two FMUs, one output feeding two of them (a == c):
    # the master sorts a batch by source and copies slices (not one contiguous slice here),
    # so a wrong copy offset or a lost fan-out shows in y = a + 10 b + 100 c.
    ssd = write_ssd(tmp_path, {"Mix": mocks["Mixer"], "Gain": mocks["Gain"],
                               "Ramp": mocks["Ramp"]},
                    ["Ramp.y -> Gain.u", "Gain.y -> Mix.b", "Ramp.y -> Mix.c", "Ramp.y -> Mix.a"],
                    stop=0.1, step=H, parameters={"Gain": {"k": 3.0, "bias": 0.25},
                                                  "Ramp": {"a": 0.5, "b": 2.0}})
    sim = cosim.CoSimulation(cosim.read_system_description(ssd), algorithm=algorithm,
                             record=["Gain.y", "Mix.y", "Ramp.y"])
    r = sim.run(recorder=cosim.MemoryRecorder()).result()
    ramp, gain = r["Ramp.y"], r["Gain.y"]
    if algorithm == "jacobi":  # every connection one step late (see the Jacobi test)
        ramp, gain = np.r_[ramp[0], ramp[:-1]], np.r_[gain[0], gain[:-1]]
    # the same float operations as the mock's getter: exact
    np.testing.assert_array_equal(r["Mix.y"], ramp + 10.0 * gain + 100.0 * ramp)


class RowByRow:
    """A recorder with only ``record`` (no ``record_block``): not a Recorder."""

    def open(self, columns, units):
        self.columns, self.rows, self.times = columns, [], []

    def record(self, t, row):
        self.times.append(t)
        self.rows.append(row.copy())

    def close(self, status):
        self.status = status


class FailsOnClose(cosim.MemoryRecorder):
    """A recorder whose close fails (a full disk at the last write, say)."""

    def close(self, status):
        self.status = status
        raise OSError(28, "No space left on device")


def test_a_recorder_failing_on_close_is_a_recording_error_at_the_last_row(mocks, tmp_path):
    ssd = write_ssd(tmp_path, {"Ramp": mocks["Ramp"]}, [], stop=0.1, step=H)
    recorder = FailsOnClose()
    with pytest.raises(cosim.RecordingError) as error:
        cosim.CoSimulation(cosim.read_system_description(ssd)).run(recorder=recorder)
    # every row was handed over before close; the error names the last communication point
    times = np.concatenate(recorder._time)
    assert len(times) == 11 and recorder.status["complete"] is True
    assert error.value.time == times[-1] == pytest.approx(0.1, abs=1e-15)
    assert "No space left on device" in str(error.value)


def test_a_recorder_without_record_block_is_refused_before_anything_runs(mocks, tmp_path):
    ssd = write_ssd(tmp_path, {"Ramp": mocks["Ramp"]}, [], stop=0.1, step=H)
    sim = cosim.CoSimulation(cosim.read_system_description(ssd))
    recorder = RowByRow()
    with pytest.raises(TypeError, match=r"recorder RowByRow: has no record_block \(a recorder "
                                        r"implements cosim.recorder.Recorder"):
        sim.run(recorder=recorder)
    assert not hasattr(recorder, "columns")  # not opened
    assert all(f.slave is None for f in sim.fmus.values())  # nothing instantiated
    assert isinstance(cosim.MemoryRecorder(), cosim.Recorder)
    assert not isinstance(recorder, cosim.Recorder)


@pytest.mark.parametrize("edit, message", [
    # an integrator's output (m.s) into a gain's input (m)
    (dict(connections=["Ramp.y -> Int.u", "Int.x -> Gain.u"]),
     r"connection Int.x -> Gain.u: units differ, 'm.s' -> 'm' \(the master converts no units\)"),
    (dict(units={"Gain.u": "rad"}),
     r"Gain.u: the SSD connector's unit is 'rad', the FMU's is 'm'"),
    (dict(units={"Gain.u": "m", "Gain.y": "m", "Ramp.y": "m"}), None),  # declared and equal
    (dict(connections=["Ramp.y -> Gain.u", "Gain.y -> Int.u", "Ramp.y -> Gain.k"]),
     "connection Ramp.y -> Gain.k: Gain.k is a fixed parameter"),
    (dict(parameters={"Gain": {"u": 1.0}}),
     r"Gain.u \(.*Gain.ssv \(u\)\): parameter set gives a value to an input that a connection "
     "also sets"),
])
def test_units_and_connections_are_checked_against_the_fmus(mocks, tmp_path, edit, message):
    spec = dict(components={"Ramp": mocks["Ramp"], "Gain": mocks["Gain"],
                            "Int": mocks["Integrator"]},
                connections=["Ramp.y -> Gain.u", "Gain.y -> Int.u"]) | edit
    if "Gain.k" in str(edit.get("connections")):  # an SSD connector for the parameter
        ssd = write_ssd(tmp_path, **spec)
        text = ssd.read_text().replace(
            '<ssd:Connector name="u" kind="input">',
            '<ssd:Connector name="k" kind="parameter"><ssc:Real/></ssd:Connector>'
            '<ssd:Connector name="u" kind="input">', 1)
        ssd.write_text(text)
    else:
        ssd = write_ssd(tmp_path, **spec)
    system = cosim.read_system_description(ssd)
    if message is None:
        cosim.CoSimulation(system)
        return
    with pytest.raises(cosim.SystemDescriptionError, match=message):
        cosim.CoSimulation(system)


def test_units_spelled_differently_agree_when_their_definitions_do(mocks, tmp_path):
    ssd = write_ssd(tmp_path, {"Ramp": mocks["Ramp"], "Gain": mocks["Gain"]},
                    ["Ramp.y -> Gain.u"], units={"Gain.u": "metre"})
    text = ssd.read_text()
    units = ('<ssd:Units><ssc:Unit name="metre"><ssc:BaseUnit m="1"/></ssc:Unit>'
             '<ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>')
    ssd.write_text(text.replace("<ssd:DefaultExperiment", units + "<ssd:DefaultExperiment"))
    cosim.CoSimulation(cosim.read_system_description(ssd))  # metre == m by definition
    ssd.write_text(ssd.read_text().replace('unit="metre"', 'unit="mm"'))
    with pytest.raises(cosim.SystemDescriptionError, match="unit is 'mm', the FMU's is 'm'"):
        cosim.CoSimulation(cosim.read_system_description(ssd))


def test_simulate_passes_every_argument_on(mocks, tmp_path):
    ssd = chain(mocks, tmp_path)  # DefaultExperiment 0 .. 0.2 s, step H
    for algorithm in ("jacobi", "gauss-seidel"):
        r = cosim.simulate(ssd, start=0.1, stop=0.2, step=0.05, record=["Ramp.y"],
                           algorithm=algorithm)
        assert list(r) == ["time", "Ramp.y"]
        np.testing.assert_allclose(r["time"], [0.1, 0.15, 0.2], rtol=0, atol=1e-15)
        np.testing.assert_allclose(r["Ramp.y"], 0.5 + 3.0 * r["time"], rtol=0, atol=1e-15)
    jacobi = cosim.simulate(ssd, algorithm=cosim.Jacobi())  # an Algorithm instance as well
    np.testing.assert_array_equal(jacobi["Gain.y"],
                                  cosim.simulate(ssd, algorithm="jacobi")["Gain.y"])


def test_parameter_overrides_make_a_new_system(mocks, tmp_path):
    from cosim.ssd import with_parameters

    system = cosim.read_system_description(chain(mocks, tmp_path))
    changed = with_parameters(system, {"Gain.k": 5.0, "Ramp.b": 1.0})
    assert changed.components["Gain"].parameters["k"] == 5.0
    assert system.components["Gain"].parameters["k"] == 2.0  # the original stays
    source = changed.components["Gain"].parameter_sources["k"]
    assert (source.type, source.unit, source.origin) == (None, None, "override Gain.k")
    r = cosim.CoSimulation(changed).run(recorder=cosim.MemoryRecorder()).result()
    np.testing.assert_allclose(r["Ramp.y"], 0.5 + 1.0 * r["time"], rtol=0, atol=4e-16)
    np.testing.assert_array_equal(r["Gain.y"], 5.0 * r["Ramp.y"])
    with pytest.raises(cosim.SystemDescriptionError) as info:
        with_parameters(system, {"Nope.k": 1.0, "Gain": 2.0, "Gain.k": 3.0})
    assert info.value.problems == [
        f"parameter 'Nope.k' (override): no component 'Nope' in {system.name} (components: "
        "Int, Gain, Ramp; a parameter is named Component.variable)",
        "parameter 'Gain' (override): names a component, not one of its variables "
        "(Gain.<variable>)"]


def test_a_variable_recorded_twice_is_refused(mocks, tmp_path):
    system = cosim.read_system_description(chain(mocks, tmp_path))
    with pytest.raises(cosim.SystemDescriptionError) as info:
        cosim.CoSimulation(system, record=["Int.x", "Gain.y", "Int.x"])
    assert info.value.problems == ["record: a variable is listed twice"]


def test_simulate_runs_the_variant_asked_for(mocks, tmp_path):
    chain(mocks, tmp_path)  # SystemStructure.ssd: 0 .. 0.2 s
    write_ssd(tmp_path, {"Int": mocks["Integrator"], "Gain": mocks["Gain"], "Ramp": mocks["Ramp"]},
              ["Ramp.y -> Gain.u", "Gain.y -> Int.u"], stop=0.1, step=H,
              parameters={"Gain": {"k": 2.0}, "Ramp": {"a": 0.5, "b": 3.0}}, name="Short")
    assert cosim.simulate(tmp_path)["time"][-1] == pytest.approx(0.2, abs=1e-15)
    assert cosim.simulate(tmp_path, variant="Short")["time"][-1] == pytest.approx(0.1, abs=1e-15)
    assert cosim.simulate(tmp_path, stop=0.15)["time"][-1] == pytest.approx(0.15, abs=1e-15)


@pytest.mark.skipif(signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL,
                    reason="SIGTERM has a handler here: the master would not install its own")
def test_a_signal_stops_the_run_at_the_next_communication_point(mocks, tmp_path, master_loop):
    """The Python loop reports progress after every step, the compiled one after each block (of
    3 rows here, the first of which holds t0): both stop at the communication point reached
    when the signal arrived, with the rows up to it."""
    seen, sent = [], []

    def progress(n, n_steps):
        seen.append((n, n_steps))
        if n >= 3 and not sent:
            sent.append(n)
            os.kill(os.getpid(), signal.SIGTERM)  # arrives during this call

    sim = cosim.CoSimulation(cosim.read_system_description(chain(mocks, tmp_path)))
    r = cosim.MemoryRecorder()
    with pytest.raises(cosim.Interrupted) as info:
        sim.run(recorder=r, progress=progress, signals=(signal.SIGTERM,))
    stop, = sent
    assert stop == (3 if master_loop == "python" else 5)
    assert seen == [(n, 20) for n in (range(4) if master_loop == "python" else (0, 2, 5))]
    assert info.value.signal == signal.SIGTERM and info.value.time == pytest.approx(stop * H)
    assert str(info.value) == f"stopped by SIGTERM at t = {stop * H:g} s"
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # put back
    assert r.result()["time"].tolist() == pytest.approx([n * H for n in range(stop + 1)])
    assert (r.status["complete"], r.status["reason"], r.status["interrupted"]) == (
        False, "interrupted", True)
    assert (r.status["algorithm"], r.status["start"], r.status["stop"], r.status["step"]) == (
        "gauss-seidel", 0.0, 0.2, H)
    assert r.status["message"] == f"stopped by SIGTERM at t = {stop * H:g} s"
    assert r.status["loop"] == master_loop


def test_a_keyboard_interrupt_inside_the_loop_is_the_users_interruption(mocks, tmp_path):
    def progress(n, n_steps):
        if n == 5:
            raise KeyboardInterrupt  # as a second Ctrl-C inside a call

    sim = cosim.CoSimulation(cosim.read_system_description(chain(mocks, tmp_path)))
    with pytest.raises(cosim.Interrupted) as info:
        sim.run(recorder=cosim.MemoryRecorder(), progress=progress)
    assert info.value.signal == signal.SIGINT and info.value.time == pytest.approx(5 * H)
    assert str(info.value) == "interrupted by the user at t = 0.05 s"


class FailingOnTheFirstRow(cosim.MemoryRecorder):
    """A recorder whose disk is full from the first row of the first block on."""

    def record_block(self, times, rows):
        error = OSError(28, "No space left on device")
        error.time = float(times[0])  # the row whose write failed
        raise error


def test_a_recording_error_keeps_the_time_of_the_row_that_failed(mocks, tmp_path):
    sim = cosim.CoSimulation(cosim.read_system_description(chain(mocks, tmp_path)))
    r = FailingOnTheFirstRow()
    with pytest.raises(cosim.RecordingError) as info:  # the first block is full at t = 2.55 s
        sim.run(stop=3.0, recorder=r)
    assert info.value.time == 0.0 and r.status["time"] == 0.0
    assert str(info.value).startswith("record at t = 0 s: writing the results failed: [Errno 28]")


# -- instantiation failures (gaps of the master's mutation run) -------------------------------
def test_an_fmu_is_extracted_into_its_own_folder_named_after_it_and_removed_at_close(
        mocks, tmp_path, monkeypatch):
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    inst = cosim.fmu.FmuInstance("Gain", mocks["Gain"])
    inst.instantiate()
    try:
        folders = list(tmp_path.iterdir())
        assert folders == [inst._scratch] and inst._scratch.name.startswith("fmu_Gain_")
        assert (inst._scratch / "modelDescription.xml").is_file()
        assert inst.slave.instanceName == "Gain"
    finally:
        inst.close()
    assert list(tmp_path.iterdir()) == [] and inst.slave is None and inst._scratch is None
    assert id(inst) not in cosim.fmu._LOGS  # its log sink is dropped with it


@pytest.mark.parametrize("fatal", [False, True])
def test_close_terminates_and_frees_once_unless_the_fmu_was_fatal(mocks, fatal):
    inst = cosim.fmu.FmuInstance("Gain", mocks["Gain"])
    inst.instantiate()
    component, slave, calls = inst.component, inst.slave, []
    terminate, free = inst._fn["fmi2Terminate"], slave.fmi2FreeInstance
    inst._fn = {**inst._fn, "fmi2Terminate": lambda c: calls.append(("terminate", c))
                or terminate(c)}
    slave.fmi2FreeInstance = lambda c: calls.append(("free", c)) or free(c)
    inst.fatal = fatal
    inst.close()
    # after fmi2Fatal the standard allows no call, not even fmi2FreeInstance
    assert calls == ([] if fatal else [("terminate", component), ("free", component)])
    assert inst.slave is None
    inst.close()  # a second close does nothing
    assert len(calls) == (0 if fatal else 2)


def test_an_archive_that_cannot_be_extracted_is_a_fatal_instantiate_naming_the_file(
        mocks, tmp_path, monkeypatch):
    import tempfile
    import zipfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))

    def damaged(path, unzipdir=None):
        raise zipfile.BadZipFile("Bad CRC-32 for file 'binaries/linux64/Gain.so'")
    monkeypatch.setattr(cosim.fmu, "extract", damaged)
    inst = cosim.fmu.FmuInstance("Gain", mocks["Gain"])
    with pytest.raises(cosim.fmu.FmiError) as info:
        inst.instantiate()
    e = info.value
    assert (e.component, e.function, e.status, e.time) == ("Gain", "fmi2Instantiate", 4, None)
    assert e.messages == [f"cannot extract {mocks['Gain']}: BadZipFile: Bad CRC-32 for file "
                          "'binaries/linux64/Gain.so'"]
    assert e.__cause__ is None and e.__suppress_context__  # `from None`: one clear line
    inst.close()
    assert list(tmp_path.iterdir()) == []


def test_a_refused_fmi2instantiate_is_fatal_with_the_fmus_log(mocks, tmp_path, monkeypatch):
    import tempfile

    from fmpy.fmi2 import FMU2Slave
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))

    def refuse(self, *args, **kwargs):
        inst.log.append("[fmi2Error] Gain: no licence for this model")  # as the logger files it
        raise Exception("Failed to instantiate FMU")
    monkeypatch.setattr(FMU2Slave, "instantiate", refuse)
    inst = cosim.fmu.FmuInstance("Gain", mocks["Gain"])
    with pytest.raises(cosim.fmu.FmiError) as info:
        inst.instantiate()
    e = info.value
    assert (e.component, e.function, e.status, e.time) == ("Gain", "fmi2Instantiate", 4, None)
    assert e.messages == ["[fmi2Error] Gain: no licence for this model"]
    assert str(e.__cause__) == "Failed to instantiate FMU" and inst.slave is None
    inst.close()  # nothing to free, the folder removed
    assert list(tmp_path.iterdir()) == []


def test_start_values_go_through_the_setter_of_their_type_enumerations_by_item(mocks):
    from types import SimpleNamespace as NS
    items = NS(items=[NS(name="low", value="1"), NS(name="high", value="3")])
    inst = cosim.fmu.FmuInstance("Gain", mocks["Gain"])
    inst.variables = {"mode": NS(name="mode", type="Enumeration", valueReference=7,
                                 declaredType=items),
                      "k": NS(name="k", type="Real", valueReference=1),
                      "n": NS(name="n", type="Integer", valueReference=2),
                      "on": NS(name="on", type="Boolean", valueReference=3),
                      "tag": NS(name="tag", type="String", valueReference=4)}
    calls = []
    inst.call = lambda function, vrs, n, values: calls.append(
        (function, list(vrs), n, list(values)))  # the C arrays as lists: n entries each
    inst.set_start_values({"mode": "high", "k": 2.5, "n": 3.0, "on": True, "tag": "a b"})
    inst.set_start_values({"mode": 1})
    assert calls == [("fmi2SetInteger", [7], 1, [3]), ("fmi2SetReal", [1], 1, [2.5]),
                     ("fmi2SetInteger", [2], 1, [3]), ("fmi2SetBoolean", [3], 1, [1]),
                     ("fmi2SetString", [4], 1, [b"a b"]), ("fmi2SetInteger", [7], 1, [1])]


# -- the command line, in process (mutmut sees no call made in a child process) --------------
def _chain_cli(mocks, tmp_path):
    return chain(mocks, tmp_path / "system")


def test_the_command_line_passes_start_stop_step_and_both_signals_on(mocks, tmp_path,
                                                                     monkeypatch, capsys):
    seen = {}

    def run(self, stop=None, step=None, start=None, recorder=None, progress=None, signals=()):
        seen.update(stop=stop, step=step, start=start, signals=signals)
        return recorder
    monkeypatch.setattr(cosim.CoSimulation, "run", run)
    out = tmp_path / "a" / "b"  # created with its parents
    assert cli(["run", str(_chain_cli(mocks, tmp_path)), "--start", "0.02", "--stop", "0.07",
                "--step", "0.01", "--out", str(out)]) == 0
    assert seen == {"stop": 0.07, "step": 0.01, "start": 0.02,
                    "signals": (signal.SIGINT, signal.SIGTERM)}
    line = capsys.readouterr().out
    assert re.fullmatch(rf"SystemStructure: 0\.05 s simulated in \d+\.\d\d s wall -> "
                        rf"{re.escape(str(out / 'SystemStructure.csv'))}\n", line), line
    assert out.is_dir()


@pytest.mark.parametrize("missing, message", [
    ("stop_time", "error: stop time: the SSD gives none; pass --stop\n"),
    ("step_size", "error: step: the SSD gives none; pass --step\n"),
])
def test_a_stop_or_step_that_neither_the_ssd_nor_the_command_gives_is_asked_for(
        mocks, tmp_path, monkeypatch, capsys, missing, message):
    import dataclasses

    import cosim.__main__ as main_module
    real = main_module.read_system_description

    def without(path, variant=None):
        system = real(path, variant)
        return dataclasses.replace(system, experiment=dataclasses.replace(
            system.experiment, **{missing: None}))
    monkeypatch.setattr(main_module, "read_system_description", without)
    assert cli(["run", str(_chain_cli(mocks, tmp_path)), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == message


@pytest.mark.parametrize("raised, status, message", [
    (cosim.Interrupted(0.05, signal.SIGTERM), 143,
     "{exc}; the rows so far are kept, the sidecar says interrupted\n"),
    (cosim.Interrupted(0.03, signal.SIGINT), 130,
     "{exc}; the rows so far are kept, the sidecar says interrupted\n"),
    (KeyboardInterrupt(), 130, "interrupted by the user (before the run started)\n"),
])
def test_an_interruption_is_its_signals_exit_status_and_one_line(mocks, tmp_path, monkeypatch,
                                                                  capsys, raised, status,
                                                                  message):
    def run(self, *args, **kwargs):
        raise raised
    monkeypatch.setattr(cosim.CoSimulation, "run", run)
    assert cli(["run", str(_chain_cli(mocks, tmp_path)), "--out", str(tmp_path / "o")]) == status
    assert capsys.readouterr().err == message.format(exc=raised)


def test_a_run_without_a_recorder_tells_every_fmu_its_start_and_stop(mocks, tmp_path,
                                                                     monkeypatch):
    told = []
    real = cosim.fmu.FmuInstance.setup

    def setup(self, start, stop):
        told.append((self.name, start, stop))
        return real(self, start, stop)
    monkeypatch.setattr(cosim.fmu.FmuInstance, "setup", setup)
    sim = cosim.CoSimulation(cosim.read_system_description(chain(mocks, tmp_path)))
    assert sim.run(stop=0.1, start=0.02) is None  # no recorder: nothing kept, nothing fails
    assert sorted(told) == [("Gain", 0.02, 0.1), ("Int", 0.02, 0.1), ("Ramp", 0.02, 0.1)]
