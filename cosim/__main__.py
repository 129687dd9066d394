"""Command line of the master.

    python -m cosim run build/SpaceRobot.ssp --variant fsmc-nominal --stop 30 --step 1e-3 \
        --out results/ [--algorithm gauss-seidel|jacobi] [--record Plant.q.x ...] \
        [--set Controller.Ks.th2=6 ...] [--log warning|info|error|none[:CATEGORY,...]]
    python -m cosim info build/SpaceRobot.ssp [--json]

``run`` writes ``results/<variant>.csv`` (+ ``.json`` status sidecar); the name is the
variant's (the .ssd file's name), ``SystemStructure`` for the default one. ``--set`` overrides
a parameter (read as its variable's type, as an .ssv value; an unknown name is refused with the
nearest ones). What the FMUs log at ``--log``'s level or above (default warning) is printed on
stderr as it comes, each distinct message once, the repeats counted and summed up at the end;
the sidecar keeps every warning and error (``warnings``, ``errors``, ``log``). ``info`` lists
the variants, FMUs, parameters with their values per variant, connections and the step order.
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
from .fmulog import log_options
from .ssd import SystemDescriptionError, read_system_description, with_parameters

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
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     dest="overrides", help="override a parameter, Component.variable=value "
                     "(repeatable), e.g. --set Controller.Ks.th2=6")
    run.add_argument("--log", default="warning", metavar="LEVEL[:CATEGORY,...]",
                     help="FMU messages printed as they come: info, warning (default), error or "
                          "none; after a colon the fmi2SetDebugLogging categories, e.g. "
                          "info:logStatusWarning,logAll")
    info = sub.add_parser("info", help="list a system's variants, FMUs, parameters per "
                                       "variant, connections and step order")
    info.add_argument("system", type=Path, help=".ssp, folder with .ssd files, or .ssd")
    info.add_argument("--json", action="store_true", help="print it as JSON")
    return parser


def overrides(items: list[str]) -> dict[str, str]:
    """``--set NAME=VALUE`` items as ``{NAME: VALUE}`` (texts; ValueError naming a bad one)."""
    out = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name.strip() or "." not in name:
            raise ValueError(f"--set {item!r}: give Component.variable=value, e.g. "
                             "--set Controller.Ks.th2=6")
        if name.strip() in out:
            raise ValueError(f"--set {name.strip()}: given twice")
        out[name.strip()] = value
    return out


def _check_out(folder: Path) -> None:
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"--out {folder}: is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {folder}: cannot create the folder: "
                          f"{exc.strerror or exc}") from None


def run(args) -> int:
    log = log_options(args.log)
    values = overrides(args.overrides)
    system = read_system_description(args.system, args.variant)
    if values:
        system = with_parameters(system, values, origin="--set", texts=True)
    exp = system.experiment
    start = exp.start_time if args.start is None else args.start
    stop = exp.stop_time if args.stop is None else args.stop
    step = exp.step_size if args.step is None else args.step
    if stop is None or step is None:
        raise ValueError(f"{'stop time' if stop is None else 'step'}: the SSD gives none; "
                         f"pass --{'stop' if stop is None else 'step'}")
    check_run_arguments(start, stop, step)
    sim = CoSimulation(system, record=args.record, algorithm=args.algorithm, log=log)
    sim.algorithm.clock(start, step)  # the algorithm's own time base may refuse the step
    _check_out(args.out)
    name = system.path.stem
    recorder = CsvRecorder(args.out / f"{name}.csv")
    tic = time.perf_counter()
    sim.run(stop, step, start, recorder, signals=(signal.SIGINT, signal.SIGTERM))
    counts = sim.fmu_log.status() if sim.fmu_log is not None else {}
    said = [f"{counts[k]} {k[:-1] if counts[k] == 1 else k}" for k in ("warnings", "errors")
            if counts.get(k)]
    print(f"{name}: {stop - start:g} s simulated in {time.perf_counter() - tic:.2f} s wall -> "
          f"{recorder.path}" + (f"; completed with {' and '.join(said)} logged by the FMUs "
                                f"(listed in {recorder.sidecar.name})" if said else ""))
    return 0


def info(args) -> int:
    import json

    from .info import describe, text
    description = describe(args.system)
    print(json.dumps(description, indent=2) if args.json else text(description))
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return run(args) if args.command == "run" else info(args)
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
