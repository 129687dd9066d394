"""The same SSP in a second FMI tool: libcosim (Open Simulation Platform) through libcosimpy.

    python -m verification.libcosim_run [--ssp build/SpaceRobot.ssp] [--stop T] [--step h]
                                 [--study] [--cases c1 c2 ...]

runs every case of the ``.ssp`` unchanged (FMUs, wiring and parameter sets as packed) in both
libcosim and our master (``cosim.simulate``) and prints the largest absolute difference per
variable group; ``--study`` repeats it for h, h/2, h/4 and prints the observed order.

Why the two differ (read in libcosim's source, commit 52cc825 of open-simulation-platform/
libcosim): ``fixed_step_algorithm::impl::do_step`` (src/cosim/algorithm/fixed_step_algorithm.cpp)
submits every simulator's ``do_step`` to a thread pool, waits for all, and only then runs
``calculate_and_transfer``, which copies every output to its connected inputs. Each
``slave_simulator::do_step`` (src/cosim/slave_simulator.cpp) is ``set_variables`` (the inputs
transferred after the *previous* step), ``fmi2DoStep``, ``get_variables``. That is a Jacobi
scheme: the Controller steps from t_n with the plant state it received at t_n, but the value of
``u`` that the Plant integrates over [t_n, t_n+1] is the Controller's output read right after
the Controller's step *to* t_n, still computed from the inputs of t_n-1 (only its error integral
is at t_n). Our master orders by direct feedthrough (Gauss-Seidel, cosim/algorithm.py): the Plant
integrates over [t_n, t_n+1] the control computed from q(t_n) and q_des(t_n). libcosim thus
delays the control by one communication step, a perturbation of O(h) in u, hence a first-order
difference in every trajectory that halves with h (``--study``).

Initialization: ``fixed_step_algorithm::impl::initialize`` iterates ``do_iteration`` (set and get
in Initialization Mode) and then calls ``fmi2ExitInitializationMode`` on all simulators in
parallel. Our FMUs compute their outputs in Initialization Mode from what is set so far
(fmus/common/slave.py), so libcosim's first control is u(t0) of the real initial state, as ours;
the one-step delay starts at the second step.

Our master's ``--algorithm jacobi`` (``cosim.algorithm.Jacobi``) is that schedule, with
libcosim's integer-nanosecond time; on the same SSP it gives libcosim's results bit for bit
(``--replay``, tests/test_libcosim.py), so the difference is the schedule, not the FMUs or the
SSP reading.

Time in libcosim is an integer number of nanoseconds: h must be a whole number of ns.
"""
from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
import zipfile
from contextlib import contextmanager
from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PAPER_VARIANTS = ("fsmc-nominal", "smc-nominal", "fsmc-disturbance", "smc-disturbance",
         "fsmc-parametric", "smc-parametric")
#: Variable groups compared, as (component, group prefix).
GROUPS = {"q": ("Plant", "q."), "qd": ("Plant", "qd."), "u": ("Controller", "u."),
          "s": ("Controller", "s.")}
NS = 1_000_000_000  # libcosim time unit: 1 ns


def _libcosim():
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    return CosimExecution, CosimObserver, CosimVariableType, CosimVariableCausality, \
        log_output_level, CosimLogLevel


def to_ns(seconds: float, what: str) -> int:
    """Seconds as whole nanoseconds (libcosim's time type); ValueError if not whole or <= 0."""
    from cosim.algorithm import whole_ns
    ns = whole_ns(seconds, what)
    if ns <= 0:
        raise ValueError(f"{what} = {seconds!r} s is not a positive whole number of ns")
    return ns


@contextmanager
def extracted(ssp: Path | str):
    """The .ssp extracted to a temporary folder (removed afterwards)."""
    folder = Path(tempfile.mkdtemp(prefix="libcosim_ssp_"))
    try:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(folder)
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _real_samples(observer, slave: int, vr: int, count: int):
    """All ``count`` samples of one Real from step 0, through libcosimc directly.

    libcosimpy 0.0.6's ``time_series_real_samples`` trims its result by counting zero step
    numbers, which also counts the genuine step 0 and so always drops the last sample."""
    from libcosimpy._internal import libcosimc, wrap_function
    values, steps, times = (c_double * count)(), (c_int64 * count)(), (c_int64 * count)()
    fn = wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples",
                       argtypes=[type(observer.ptr()), c_int, c_uint32, c_int64, c_size_t,
                                 POINTER(c_double), POINTER(c_int64), POINTER(c_int64)],
                       restype=c_int64)
    n = fn(observer.ptr(), slave, vr, 0, count, values, steps, times)
    if n != count:
        raise RuntimeError(f"libcosim returned {n} samples of slave {slave} vr {vr}, "
                           f"expected {count}")
    return np.array(times[:n]) / NS, np.array(steps[:n]), np.array(values[:n])


def run_libcosim(ssp: Path | str, case: str = "fsmc-nominal", stop: float = 30.0,
                 step: float | None = None, record: str = "outputs") -> dict[str, np.ndarray]:
    """Run variant ``case`` of ``ssp`` in libcosim from 0 to ``stop`` with a fixed step.

    ``step`` defaults to the SSD's osp:FixedStepAlgorithm baseStepSize; any other value is
    passed to libcosim as the fixed step of the execution. Returns ``{"time": ...,
    "Component.variable": ...}`` with every output of every FMU (``record="outputs"``), in the
    units of the FMUs, sampled at every communication point 0, h, ..., stop.
    """
    CosimExecution, CosimObserver, VarType, Causality, log_level, Level = _libcosim()
    log_level(Level.ERROR)
    with extracted(ssp) as folder:
        ssd = folder / f"{case}.ssd"
        if not ssd.is_file():
            raise FileNotFoundError(f"{ssp}: no variant {case}.ssd")
        if step is None:
            execution = CosimExecution.from_ssp_file(str(ssd))
            from cosim.ssd import read_system_description
            step = read_system_description(ssd).experiment.step_size
        else:
            execution = CosimExecution.from_ssp_file(str(ssd), step_size=to_ns(step, "step"))
        h_ns, stop_ns = to_ns(step, "step"), to_ns(stop, "stop")
        if stop_ns % h_ns:
            raise ValueError(f"stop = {stop} s is not a whole number of steps of {step} s")
        n_steps = stop_ns // h_ns
        observer = CosimObserver.create_time_series(buffer_size=n_steps + 1)
        execution.add_observer(observer)
        watched = []
        for info in execution.slave_infos():
            name, index = info.name.decode(), info.index
            for var in execution.slave_variables(index):
                if var.type == VarType.REAL.value and var.causality == Causality.OUTPUT.value:
                    observer.start_time_series(index, var.reference, VarType.REAL)
                    watched.append((f"{name}.{var.name.decode()}", index, var.reference))
        if not execution.simulate_until(stop_ns):
            from libcosimpy._internal import get_last_error_message
            raise RuntimeError(f"libcosim failed in {case}: {get_last_error_message()}")
        out: dict[str, np.ndarray] = {}
        for key, index, vr in watched:
            t, steps, values = _real_samples(observer, index, vr, n_steps + 1)
            if "time" not in out:
                if not np.array_equal(steps, np.arange(n_steps + 1)):
                    raise RuntimeError("libcosim samples are not steps 0..N")
                out["time"] = t  # libcosim's own communication points, n h_ns / 1e9 s
            out[key] = values
        del execution, observer  # frees the FMU instances now
    return dict(sorted(out.items(), key=lambda kv: (kv[0] != "time", kv[0])))


def run_master(ssp: Path | str, case: str, stop: float, step: float,
               algorithm: str = "gauss-seidel") -> dict[str, np.ndarray]:
    """Our master on the same variant (every output recorded); ``algorithm="jacobi"`` is
    libcosim's schedule (cosim/algorithm.py) and gives libcosim's bits."""
    from cosim import simulate
    return simulate(ssp, variant=case, stop=stop, step=step, algorithm=algorithm)


def compare(a: dict, b: dict, skip_first: bool = True) -> dict[str, float]:
    """Largest |a - b| per variable group (over all time rows, or from t1 if ``skip_first``:
    the t0 rows are initial values, reported apart).
    ``u_mean`` is the mean |difference| of u over time and channels: under SMC, u switches
    with sgn(s), a one-step shift of a switch is a jump of the full switching amplitude, so the
    largest difference of u does not shrink with h but its time average does."""
    if not np.allclose(a["time"], b["time"], rtol=0, atol=1e-12):
        raise ValueError("the two runs do not share their time grid")
    first = 1 if skip_first else 0
    diffs = {}
    for group, (comp, prefix) in GROUPS.items():
        keys = [k for k in a if k.startswith(f"{comp}.{prefix}")]
        if not keys or any(k not in b for k in keys):
            raise KeyError(f"group {group}: keys missing in one run")
        diffs[group] = max(float(np.max(np.abs(a[k][first:] - b[k][first:]))) for k in keys)
        if group == "u":
            diffs["u_mean"] = float(np.mean([np.mean(np.abs(a[k][first:] - b[k][first:]))
                                             for k in keys]))
    return diffs


COLUMNS = (*GROUPS, "u_mean")


def _row(label: str, diffs: dict) -> str:
    return f"{label:<22}" + "".join(f"{diffs[g]:>12.3e}" if g in diffs else " " * 12
                                    for g in COLUMNS)


def _header(first: str) -> str:
    return f"{first:<22}" + "".join(f"{g:>12}" for g in COLUMNS)


def max_difference(a: dict, b: dict) -> float:
    """Largest |a - b| over every shared variable and time row."""
    return max(float(np.max(np.abs(a[k] - b[k]))) for k in a if k != "time" and k in b)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=ROOT / "build" / "SpaceRobot.ssp")
    parser.add_argument("--stop", type=float, default=30.0, help="horizon (s), default 30")
    parser.add_argument("--step", type=float, default=1e-3, help="step (s), default 1e-3")
    parser.add_argument("--cases", nargs="+", choices=PAPER_VARIANTS, default=list(PAPER_VARIANTS))
    parser.add_argument("--study", action="store_true",
                        help="also run h/2 and h/4 and print the observed order per group")
    parser.add_argument("--replay", action="store_true",
                        help="also run libcosim's schedule in our master (--algorithm jacobi) "
                             "and print its largest difference to libcosim over all outputs")
    args = parser.parse_args(argv)
    if not args.ssp.is_file():
        print(f"{args.ssp} not found: run `python build_fmus.py` first", file=sys.stderr)
        return 2
    steps = [args.step, args.step / 2, args.step / 4] if args.study else [args.step]
    print(f"max |libcosim - master| per group over t in [h, {args.stop:g}] s; units: q m|rad, "
          "qd m/s|rad/s, u N|N.m, s m/s|rad/s; u_mean = mean |du|")
    table: dict[str, list[dict]] = {}
    for case in args.cases:
        print(_header(f"{case}, h (s)"))
        for h in steps:
            lc = run_libcosim(args.ssp, case, args.stop, h)
            ms = run_master(args.ssp, case, args.stop, h)
            d = compare(lc, ms)
            table.setdefault(case, []).append(d)
            print(_row(f"  {h:g}", d))
            if h == steps[0]:
                t0 = {g: max(abs(lc[k][0] - ms[k][0]) for k in lc if k.startswith(f"{c}.{p}"))
                      for g, (c, p) in GROUPS.items()}
                print(_row("  (row t0 alone)", t0))
            if args.replay:
                jacobi = run_master(args.ssp, case, args.stop, h, "jacobi")
                print(f"  our master's jacobi algorithm, h = {h:g}: max |difference| = "
                      f"{max_difference(lc, jacobi):.3g}")
        for i, (a, b) in enumerate(zip(table[case], table[case][1:])):
            o = {g: math.log2(a[g] / b[g]) if b[g] > 0 else float("nan") for g in COLUMNS}
            print(f"  order h/{2**i}->h/{2**(i + 1)}".ljust(22)
                  + "".join(f"{o[g]:>12.2f}" for g in COLUMNS))
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
