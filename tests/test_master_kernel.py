"""The master's compiled loop (cosim/_kernel.c through cosim.kernel) against its Python loop.

Three levels: the C loop alone, driven with ctypes callbacks in place of FMI functions (what
each op does, rows, the failure it reports); the two loops on the same mock systems (numbers
and Integer/Boolean transfers, faults); the two loops on the robot's native and pythonfmu
FMUs, bit for bit. Every test of tests/test_master_mock.py also runs under both loops (its
``master_loop`` fixture). Skipped, with the reason, where the extension was not built.
"""
from __future__ import annotations

import ctypes
from ctypes import CFUNCTYPE, POINTER, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim import execution, kernel
from master_mocks import build_mocks, write_ssd

ROOT = Path(__file__).resolve().parent.parent
needs_kernel = pytest.mark.skipif(not kernel.AVAILABLE, reason="cosim._kernel was not built "
                                  "(no C compiler when the package was installed)")
DO_STEP = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)
TRANSFER = CFUNCTYPE(c_int, c_void_p, POINTER(c_uint), c_size_t, c_void_p)


def _address(f) -> int:
    return ctypes.cast(f, c_void_p).value


def _run(ops, times, sizes, outputs, rows=None):
    """Run the C loop on ``ops`` (kernel.Op) for len(sizes) steps; (steps done, failure)."""
    part = kernel.Compiled(ops, None)
    program = kernel.Program([part])
    n = len(sizes)
    done = program.run(np.asarray(times, float), np.asarray(sizes, float), n, outputs,
                       None if rows is None else rows.ctypes.data)
    return done, (program._failed_op.value, program._failed_status.value) if done < n else None


# -- the C loop alone ----------------------------------------------------------------------------
@needs_kernel
def test_the_c_loop_steps_at_the_given_times_and_copies_a_row_after_each_step():
    outputs = np.zeros(2)
    seen = []

    @DO_STEP
    def do_step(component, t, h, no_set_prior):
        seen.append((component, t, h, no_set_prior))
        outputs[:] = (t + h, len(seen))  # what a get would have read after this step
        return 0

    rows = np.full((3, 2), -1.0)
    ops = [kernel.op(kernel.STEP, function=_address(do_step), component=7)]
    done, failure = _run(ops, [0.0, 0.25, 0.5, 0.75], [0.25, 0.25, 0.5], outputs, rows)
    assert (done, failure) == (3, None)
    assert seen == [(7, 0.0, 0.25, 1), (7, 0.25, 0.25, 1), (7, 0.5, 0.5, 1)]
    assert rows.tolist() == [[0.25, 1.0], [0.5, 2.0], [1.0, 3.0]]


@needs_kernel
@pytest.mark.parametrize("status, done", [(0, 4), (1, 4), (2, 2), (3, 2), (4, 2)])
def test_a_call_worse_than_warning_stops_the_c_loop_where_it_failed(status, done):
    calls = []

    @TRANSFER
    def get(component, vr, n, values):
        calls.append((component, [vr[i] for i in range(n)]))
        return status if len(calls) == 3 else 0

    vrs = (c_uint * 2)(5, 9)
    target = np.zeros(2)
    ops = [kernel.op(kernel.COPY, 0, target.ctypes.data, target.ctypes.data),
           kernel.op(kernel.CALL, 2, target.ctypes.data, function=_address(get), component=3,
                     vr=ctypes.addressof(vrs))]
    ran, failure = _run(ops, np.arange(5.0), np.ones(4), np.zeros(1))
    assert ran == done
    assert failure == (None if done == 4 else (1, status))  # op 1 (the call), its status
    assert calls[0] == (3, [5, 9])


@needs_kernel
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_value_stops_the_c_loop_with_its_own_status(bad):
    values = np.zeros(3)
    step = [0]

    @DO_STEP
    def do_step(component, t, h, flag):
        step[0] += 1
        values[2] = bad if step[0] == 2 else 1.0
        return 0

    ops = [kernel.op(kernel.STEP, function=_address(do_step)),
           kernel.op(kernel.FINITE, 3, values.ctypes.data)]
    rows = np.zeros((4, 3))
    done, failure = _run(ops, np.arange(5.0), np.ones(4), values, rows)
    assert (done, failure) == (1, (1, kernel.NON_FINITE))
    assert rows[0].tolist() == [0.0, 0.0, 1.0] and not rows[1:].any()  # no row of the bad step


@needs_kernel
def test_conversions_and_copies_of_the_c_loop_match_numpy():
    doubles = np.array([3.0, -2.0, 7.9, -7.9, 0.0])
    ints = np.zeros(5, dtype=np.int32)
    back = np.zeros(5)
    gathered = np.zeros(3)
    ops = [kernel.op(kernel.TO_INT, 5, ints.ctypes.data, doubles.ctypes.data),
           kernel.op(kernel.TO_DOUBLE, 5, back.ctypes.data, ints.ctypes.data),
           kernel.op(kernel.COPY, 2, gathered.ctypes.data, doubles[3:].ctypes.data),
           kernel.op(kernel.COPY, 1, gathered[2:].ctypes.data, doubles.ctypes.data)]
    assert _run(ops, [0.0, 1.0], [1.0], np.zeros(1)) == (1, None)
    expected = np.zeros(5, dtype=np.int32)
    np.copyto(expected, doubles, casting="unsafe")  # what the Python setter does
    assert ints.tolist() == expected.tolist() == [3, -2, 7, -7, 0]
    assert back.tolist() == [3.0, -2.0, 7.0, -7.0, 0.0]
    assert gathered.tolist() == [-7.9, 0.0, 3.0]


def test_only_ctypes_functions_have_an_address_for_the_c_loop():
    assert kernel.address(lambda *a: 0) is None  # a test's fake library: Python loop
    assert kernel.address(DO_STEP(lambda *a: 0)) is not None
    assert kernel.around(None, after=[kernel.op(kernel.COPY)]) is None


# -- both loops on mock systems ------------------------------------------------------------------
@pytest.fixture(scope="module")
def mocks(tmp_path_factory):
    return build_mocks(tmp_path_factory.mktemp("mocks"))


def _both(ssd, algorithm="gauss-seidel"):
    """Rows and status (and the error's text) of the Python and the compiled loop."""
    out = {}
    for loop in ("python", "compiled"):
        sim = cosim.CoSimulation(cosim.read_system_description(ssd), algorithm=algorithm)
        r = cosim.MemoryRecorder()
        try:
            sim.run(recorder=r, loop=loop)
        except cosim.SimulationError as exc:
            r.error = str(exc)
        out[loop] = r
    return out["python"], out["compiled"]


def _same(a, b):
    ra, rb = a.result(), b.result()
    assert list(ra) == list(rb)
    for column in ra:
        assert np.array_equal(ra[column], rb[column]), column
    sa, sb = dict(a.status), dict(b.status)
    assert (sa.pop("loop"), sb.pop("loop")) == ("python", "compiled")
    assert sa == sb
    assert getattr(a, "error", None) == getattr(b, "error", None)


@pytest.fixture
def small_blocks(monkeypatch):
    monkeypatch.setattr(execution._RowBlock, "BLOCK_ROWS", 3)


@needs_kernel
@pytest.mark.fmu
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_integer_and_boolean_transfers_are_the_same_in_both_loops(mocks, tmp_path, algorithm,
                                                                   small_blocks):
    ssd = write_ssd(tmp_path, {"Count": mocks["Counter"], "Sink": mocks["Sink"]},
                    ["Count.n -> Sink.n", "Count.odd -> Sink.odd"], stop=0.1, step=0.01,
                    parameters={"Count": {"by": 3}})
    python, compiled = _both(ssd, algorithm)
    _same(python, compiled)
    assert compiled.result()["Sink.n_seen"][-1] > 0 and compiled.status["complete"]


@needs_kernel
@pytest.mark.fmu
@pytest.mark.parametrize("mode", [1, 2, 3])
def test_a_fault_is_reported_the_same_by_both_loops(mocks, tmp_path, mode, small_blocks):
    ssd = write_ssd(tmp_path, {"Fault": mocks["Fault"], "Gain": mocks["Gain"]},
                    ["Fault.y -> Gain.u"], stop=0.2, step=0.01,
                    parameters={"Fault": {"t_fail": 0.075, "mode": mode}})
    python, compiled = _both(ssd)
    _same(python, compiled)
    assert not compiled.status["complete"] and compiled.status["failed_component"] == "Fault"


@needs_kernel
@pytest.mark.fmu
def test_string_transfers_run_in_python_and_compiled_says_why_it_cannot(mocks, tmp_path):
    ssd = write_ssd(tmp_path, {"Count": mocks["Counter"], "Sink": mocks["Sink"]},
                    ["Count.label -> Sink.label"], stop=0.05, step=0.01)
    sim = cosim.CoSimulation(cosim.read_system_description(ssd))
    assert sim.run(recorder=cosim.MemoryRecorder()).status["loop"] == "python"
    sim = cosim.CoSimulation(cosim.read_system_description(ssd))
    r = cosim.MemoryRecorder()
    with pytest.raises(ValueError, match="moves String values, which only the Python loop"):
        sim.run(loop="compiled", recorder=r)
    # refused before anything ran: no recorder opened, no FMU instantiated
    assert not hasattr(r, "status") and all(f.slave is None for f in sim.fmus.values())


@pytest.mark.fmu
def test_without_the_extension_the_python_loop_runs(mocks, tmp_path, monkeypatch):
    monkeypatch.setattr(kernel, "AVAILABLE", False)
    ssd = write_ssd(tmp_path, {"Ramp": mocks["Ramp"], "Gain": mocks["Gain"]},
                    ["Ramp.y -> Gain.u"], stop=0.05, step=0.01)
    sim = cosim.CoSimulation(cosim.read_system_description(ssd))
    assert sim.run(recorder=cosim.MemoryRecorder()).status["loop"] == "python"
    sim = cosim.CoSimulation(cosim.read_system_description(ssd))
    with pytest.raises(ValueError, match="cosim._kernel was not built"):
        sim.run(loop="compiled", recorder=cosim.MemoryRecorder())
    with pytest.raises(ValueError, match="loop = 'fast': must be one of auto, compiled, python"):
        cosim.CoSimulation(cosim.read_system_description(ssd)).run(loop="fast")


# -- both loops on the robot --------------------------------------------------------------------
NATIVE = ROOT / "build" / "native" / "SpaceRobot.ssp"


@needs_kernel
@pytest.mark.fmu
@pytest.mark.skipif(not NATIVE.is_file(), reason="no native FMUs (make native)")
@pytest.mark.parametrize("case", ["fsmc-nominal", "smc-disturbance", "fsmc-parametric"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_robot_on_native_fmus_is_bit_for_bit_the_same_in_both_loops(case, algorithm):
    from study.runs import RECORD
    out = {}
    for loop in ("python", "compiled"):
        system = cosim.read_system_description(NATIVE, case)
        r = cosim.CoSimulation(system, record=RECORD, algorithm=algorithm).run(
            stop=2.0, step=1e-3, recorder=cosim.MemoryRecorder(), loop=loop)
        assert r.status["complete"] and r.status["loop"] == loop
        out[loop] = r.result()
    for column in out["python"]:
        assert np.array_equal(out["python"][column], out["compiled"][column]), column


@needs_kernel
@pytest.mark.fmu
def test_the_robot_on_pythonfmu_fmus_is_bit_for_bit_the_same_in_both_loops(ssp):
    out = {}
    for loop in ("python", "compiled"):
        system = cosim.read_system_description(ssp, "smc-nominal")
        r = cosim.CoSimulation(system).run(stop=0.1, step=1e-3, recorder=cosim.MemoryRecorder(),
                                           loop=loop)
        assert r.status["complete"] and r.status["loop"] == loop
        out[loop] = r.result()
    for column in out["python"]:
        assert np.array_equal(out["python"][column], out["compiled"][column]), column
