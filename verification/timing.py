"""What the benchmarks share: the run they time, what it records, and the stopwatches.

``verification.bench`` (the pythonfmu rows, ``make bench``) and ``verification.native_bench``
(the native rows) both time ``CASE`` through our master recording ``FLOOR_RECORD``, the floor's
variables, so that every row does the same work.
"""
from __future__ import annotations

import time
from collections import defaultdict
from pathlib import Path

from cosim import CoSimulation
from cosim.recorder import MemoryRecorder
from cosim.ssd import read_system_description
from spacerobot import config as cfg

CASE = "fsmc-nominal"


def stopwatch(f, *args, **kwargs) -> tuple[float, object]:
    """(wall seconds, result) of f(*args, **kwargs)."""
    tic = time.perf_counter()
    result = f(*args, **kwargs)
    return time.perf_counter() - tic, result


#: What the floor records, so the master is timed doing the same work.
FLOOR_RECORD = ([f"Plant.{g}.{c}" for g in ("q", "qd") for c in cfg.COORDINATES]
                + [f"Trajectory.{g}.{c}" for g in ("q_des", "qd_des", "qdd_des")
                   for c in cfg.COORDINATES]
                + [f"Controller.u.{c}" for c in cfg.CHANNELS]
                + [f"Disturbance.d.{c}" for c in cfg.CHANNELS]
                + [f"Controller.s.{c}" for c in cfg.COORDINATES]
                + [f"Plant.ee.{a}" for a in "xyz"])


def master(ssp: Path, stop: float, step: float, loop: str = "auto") -> float:
    """Wall seconds of our master (set-up, run, recording the floor's variables to memory,
    free), with its compiled loop where it can (``loop``: see ``CoSimulation.run``)."""
    def run():
        sim = CoSimulation(read_system_description(ssp, CASE), record=FLOOR_RECORD)
        sim.run(stop=stop, step=step, recorder=MemoryRecorder(), loop=loop)
    return stopwatch(run)[0]


def libcosim(ssp: Path, stop: float, step: float) -> float | None:
    """Wall seconds of libcosim on the same .ssp, or None if libcosimpy is missing."""
    try:
        from .libcosim_run import run_libcosim
    except ImportError:
        return None
    try:
        return stopwatch(run_libcosim, ssp, CASE, stop, step)[0]
    except ImportError:
        return None



class TimedCoSimulation(CoSimulation):
    """The master with a stopwatch around every FMI call, per FMU and call kind. ``clock``:
    wall time by default; a subclass may count CPU time (``time.thread_time``). The wrapped
    calls have no compiled form: this runs the Python loop."""

    clock = staticmethod(time.perf_counter)

    def initialize(self, start: float, stop: float) -> None:
        super().initialize(start, stop)
        self.times: dict[tuple[str, str], float] = defaultdict(float)
        clock = self.clock

        def timed(f, key):
            def wrapper(*args):
                tic = clock()
                f(*args)
                self.times[key] += clock() - tic
            return wrapper

        algorithm = self.algorithm
        algorithm.calls = [(n, kind, timed(f, (n, kind))) for n, kind, f in algorithm.calls]
        algorithm.steppers = [(n, timed(f, (n, "doStep"))) for n, f in algorithm.steppers]
