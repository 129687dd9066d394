"""Where the master's time goes in what users run: CPU seconds of one run, by recording choice.

    python -m verification.master_speed [--ssp build/SpaceRobot.ssp] [--stop 20] [--repeat 1]

Prints CPU seconds (``time.process_time``, which the other users of a shared machine do not
inflate as they do wall time) and wall seconds of:

* ``cli-csv``: ``python -m cosim run SSP --stop T`` as a user types it (its default: every output
  of every FMU to CSV), in a child process (CPU of the child);
* ``memory-all``: the same run in memory (every output, no CSV);
* ``memory-connected``: only the outputs that connections need (nothing else is read, so the
  Plant's derived outputs are never computed);
* ``csv-format``: formatting and writing the CSV alone, for the rows of ``memory-all``.

Numbers only; no assertion (the tests never assert times).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .bench import cli_run

ROOT = Path(__file__).resolve().parent.parent


def _cpu_wall(f, *args, **kwargs):
    cpu, wall = time.process_time(), time.perf_counter()
    out = f(*args, **kwargs)
    return time.process_time() - cpu, time.perf_counter() - wall, out


def main(argv=None) -> int:
    from cosim import CoSimulation
    from cosim.recorder import CsvRecorder, MemoryRecorder
    from cosim.ssd import read_system_description

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=ROOT / "build" / "SpaceRobot.ssp")
    parser.add_argument("--stop", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=1, help="runs per row (the best is kept)")
    args = parser.parse_args(argv)
    system = read_system_description(args.ssp)
    rows = {}

    def best(key, f):
        results = [f() for _ in range(args.repeat)]
        rows[key] = min(results)

    best("cli-csv", lambda: cli_run(args.ssp, args.stop)[::-1])
    holder = {}

    def memory_all():
        cpu, wall, rec = _cpu_wall(CoSimulation(system).run, stop=args.stop,
                                   recorder=MemoryRecorder())
        holder["rec"] = rec
        return cpu, wall
    best("memory-all", memory_all)
    connected = sorted({f"{c.start_element}.{c.start_connector}" for c in system.connections})
    best("memory-connected", lambda: _cpu_wall(CoSimulation(system, record=connected).run,
                                               stop=args.stop, recorder=MemoryRecorder())[:2])
    rec = holder["rec"]
    data = rec.result()

    def csv_only():
        with tempfile.TemporaryDirectory() as out:
            csv = CsvRecorder(Path(out) / "x.csv")
            cpu, wall = time.process_time(), time.perf_counter()
            csv.open(rec.columns, rec.units)
            csv.record_block(data["time"], np.column_stack([data[c] for c in rec.columns]))
            csv.close({"complete": True})
            return time.process_time() - cpu, time.perf_counter() - wall
    best("csv-format", csv_only)
    n = len(data["time"])
    print(f"{n} rows x {len(rec.columns)} columns, stop = {args.stop:g} s")
    print(f"{'run':<18}{'CPU s':>8}{'wall s':>8}{'CPU us/row':>12}")
    for key, (cpu, wall) in rows.items():
        print(f"{key:<18}{cpu:>8.2f}{wall:>8.2f}{cpu / n * 1e6:>12.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
