"""Command line of the master.

    python -m cosim run build/SpaceRobot.ssp --variant fsmc-nominal --stop 30 --step 1e-3 \
        --out results/ [--algorithm gauss-seidel|jacobi] [--record Plant.q.x ...]

writes ``results/<variant>.csv`` (+ ``.json`` status sidecar); the name is the variant's (the
.ssd file's name), ``SystemStructure`` for the default one.
Exit status: 0 on success; 1 if the simulation failed (the CSV holds the rows up to the failure
and the sidecar says why); 2 if the run was refused before it started (bad arguments, an
invalid system description, an output that another run is writing or that cannot be written);
130 if the user interrupted it with Ctrl-C, 143 if it got SIGTERM (the run stops at the next
communication point; rows kept, sidecar ``interrupted: true``).
Every error is reported on stderr as one line naming the file, variable or value (an FMU
failure adds the FMU's last log messages below it).
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from .algorithm import ALGORITHMS
from .execution import CoSimulation, Interrupted, check_run_arguments
from .fmu import SimulationError
from .recorder import CsvRecorder, OutputError
from .ssd import SystemDescriptionError, read_system_description

INTERRUPTED = 130  # the shell's status for a process ended by SIGINT


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m cosim", description=__doc__.splitlines()[1])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run one system variant and record it")
    run.add_argument("system", type=Path, help=".ssp, folder with SystemStructure.ssd, or .ssd")
    run.add_argument("--variant", help="SSD variant inside the .ssp or folder "
                                       "(default SystemStructure)")
    run.add_argument("--start", type=float, help="start time [s] (default: the SSD's)")
    run.add_argument("--stop", type=float, help="stop time [s] (default: the SSD's)")
    run.add_argument("--step", type=float, help="communication step [s] (default: the SSD's)")
    run.add_argument("--algorithm", choices=list(ALGORITHMS), default="gauss-seidel",
                     help="stepping algorithm (default gauss-seidel: feedthrough order, no "
                          "hidden delay; jacobi: libcosim's schedule)")
    run.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    run.add_argument("--record", nargs="*", help="Component.variable names (default: all outputs)")
    return parser


def _check_out(folder: Path) -> None:
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"--out {folder}: is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {folder}: cannot create the folder: "
                          f"{exc.strerror or exc}") from None


def run(args) -> int:
    system = read_system_description(args.system, args.variant)
    exp = system.experiment
    start = exp.start_time if args.start is None else args.start
    stop = exp.stop_time if args.stop is None else args.stop
    step = exp.step_size if args.step is None else args.step
    if stop is None or step is None:
        raise ValueError(f"{'stop time' if stop is None else 'step'}: the SSD gives none; "
                         f"pass --{'stop' if stop is None else 'step'}")
    check_run_arguments(start, stop, step)
    sim = CoSimulation(system, record=args.record, algorithm=args.algorithm)
    sim.algorithm.clock(start, step)  # the algorithm's own time base may refuse the step
    _check_out(args.out)
    name = system.path.stem
    recorder = CsvRecorder(args.out / f"{name}.csv")
    tic = time.perf_counter()
    sim.run(stop, step, start, recorder, signals=(signal.SIGINT, signal.SIGTERM))
    print(f"{name}: {stop - start:g} s simulated in {time.perf_counter() - tic:.2f} s wall -> "
          f"{recorder.path}")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return run(args)
    except (SystemDescriptionError, ValueError) as exc:  # OutputError is a ValueError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"simulation failed: {exc}", file=sys.stderr)
        return 1
    except Interrupted as exc:
        print(f"{exc}; the rows so far are kept, the sidecar says interrupted",
              file=sys.stderr)
        return 128 + exc.signal
    except KeyboardInterrupt:
        print("interrupted by the user (before the run started)", file=sys.stderr)
        return INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
