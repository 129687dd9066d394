"""Running the paper's six cases through the co-simulation master, one process per case.

``run_all`` runs every case of ``spacerobot.variants.PAPER_VARIANTS`` in a process pool (one tqdm bar
per run) into ``<out>/<case>.csv`` (+ ``<case>.json`` status sidecar): time, q, qd, q_des, u, s
and the end effector (``RECORD``).
"""
from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from cosim import CoSimulation
from cosim.recorder import CsvRecorder, MemoryRecorder
from cosim.ssd import read_system_description, with_parameters
from spacerobot.config import CHANNELS, COORDINATES, Q_START
from spacerobot.variants import PAPER_VARIANTS

#: What each case's CSV holds (besides time).
RECORD = ([f"Plant.q.{c}" for c in COORDINATES] + [f"Plant.qd.{c}" for c in COORDINATES]
          + [f"Trajectory.q_des.{c}" for c in COORDINATES]
          + [f"Controller.u.{c}" for c in CHANNELS] + [f"Controller.s.{c}" for c in COORDINATES]
          + [f"Plant.ee.{a}" for a in "xyz"])


def deviation_overrides(deviation) -> dict:
    """Parameter values that start the plant at Q_START + ``deviation`` (paper order, m, rad)."""
    return {f"Plant.q0.{c}": float(q) for c, q in zip(COORDINATES, Q_START + np.asarray(deviation))}


class _CsvAndMemory:
    """A recorder that hands every row to a CsvRecorder and a MemoryRecorder: the study
    analyses its runs from memory instead of parsing the CSVs it has just written."""

    def __init__(self, csv: CsvRecorder):
        self.csv, self.memory = csv, MemoryRecorder()

    def open(self, columns, units):
        self.csv.open(columns, units)
        self.memory.open(columns, units)

    def record_block(self, times, rows):
        self.csv.record_block(times, rows)
        self.memory.record_block(times, rows)

    def close(self, status):
        self.memory.close(status)
        self.csv.close(status)


def run_case(ssp: str, case: str, out: str, stop: float, step: float, position: int = 0,
             bar: bool = True, deviation=None, keep: bool = False) -> dict:
    """Run one case through the master into ``out/<case>.csv``; return its status and wall time
    (s). ``deviation`` (9 values, m and rad) overrides the case's initial deviation. ``keep``:
    the status also holds the recorded columns under ``"columns"`` (``{name: array}``, the
    same numbers as ``read_csv`` of the CSV gives)."""
    from tqdm import tqdm
    system = read_system_description(ssp, case)
    if deviation is not None:
        system = with_parameters(system, deviation_overrides(deviation))
    sim = CoSimulation(system, record=RECORD)
    csv = CsvRecorder(Path(out) / f"{case}.csv")
    recorder = _CsvAndMemory(csv) if keep else csv
    n_steps = int(round(stop / step))
    progress_bar = tqdm(total=n_steps, desc=f"{case:17s}", position=position, leave=True,
                        unit="step", mininterval=0.5, disable=not bar, dynamic_ncols=True)
    every = max(1, n_steps // 200)

    def progress(n: int, total: int) -> None:  # per step or per block of steps (the loops)
        if n - progress_bar.n >= every or n == total:
            progress_bar.update(n - progress_bar.n)

    tic = time.perf_counter()
    try:
        sim.run(stop=stop, step=step, start=0.0, recorder=recorder, progress=progress)
    finally:
        progress_bar.close()
    wall = time.perf_counter() - tic
    status = json.loads(csv.sidecar.read_text())
    kept = {"columns": recorder.memory.result()} if keep else {}
    return {"case": case, "csv": str(csv.path), "wall": wall, **status, **kept}


def run_all(ssp: Path, out: Path, stop: float, step: float, jobs: int, bar: bool = True,
            deviation=None, keep: bool = False) -> dict:
    """Run every case in a process pool of ``jobs`` workers; ``{case: status}`` (with the
    recorded ``"columns"`` if ``keep``, see ``run_case``)."""
    out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {case: pool.submit(run_case, str(ssp), case, str(out), stop, step, i, bar,
                                     deviation, keep)
                   for i, case in enumerate(PAPER_VARIANTS)}
        return {case: f.result() for case, f in futures.items()}
