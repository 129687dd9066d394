"""Command line of the master.

    python -m cosim run build/SpaceRobot.ssp --variant fsmc-nominal --stop 30 --step 1e-3 \
        --out results/

writes ``results/<variant>.csv`` (+ ``.json`` status sidecar).
Exit status 0 on success, 1 if the simulation failed (the CSV holds the rows up to the
failure and the sidecar says why), 2 on bad arguments or an invalid system description.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .algorithm import CoSimulation, check_run_arguments
from .fmu import FmiError
from .recorder import CsvRecorder
from .ssd import SystemDescriptionError, read_system_description


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m cosim", description=__doc__.splitlines()[1])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run one system variant and record it")
    run.add_argument("system", type=Path, help=".ssp, folder with SystemStructure.ssd, or .ssd")
    run.add_argument("--variant", help="SSD variant inside the .ssp (default SystemStructure)")
    run.add_argument("--start", type=float, help="start time [s] (default: the SSD's)")
    run.add_argument("--stop", type=float, help="stop time [s] (default: the SSD's)")
    run.add_argument("--step", type=float, help="communication step [s] (default: the SSD's)")
    run.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    run.add_argument("--record", nargs="*", help="Component.variable names (default: all outputs)")
    return parser


def _check_out(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    if not os.access(folder, os.W_OK):
        raise ValueError(f"--out {folder}: folder is not writable")


def run(args) -> int:
    system = read_system_description(args.system, args.variant)
    exp = system.experiment
    start = exp.start_time if args.start is None else args.start
    stop = exp.stop_time if args.stop is None else args.stop
    step = exp.step_size if args.step is None else args.step
    check_run_arguments(start, stop, step)
    _check_out(args.out)
    name = args.variant or "SystemStructure"
    recorder = CsvRecorder(args.out / f"{name}.csv")
    tic = time.perf_counter()
    CoSimulation(system, record=args.record).run(stop, step, start, recorder)
    print(f"{name}: {stop - start:g} s simulated in {time.perf_counter() - tic:.2f} s wall -> "
          f"{recorder.path}")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return run(args)
    except (SystemDescriptionError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except FmiError as exc:
        print(f"simulation failed: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
