"""Benchmark: what the co-simulation costs on top of the physics.

    python -m verification.bench [--ssp build/SpaceRobot.ssp] [--native build/native]
                                 [--out results/bench.json] [--quick]

In one invocation, on this machine, for the nominal FSMC case (20 s simulated, 1 ms step):

1. physics floor: ``spacerobot.simulation.simulate``, the same core calls with no FMI;
2. our master running the pythonfmu FMUs through fmpy (recording the floor's variables in
   memory);
3. libcosim (libcosimpy) running the same .ssp (if libcosimpy is installed);

then a breakdown of the master's time per FMU and call kind and per-call times of the dynamics
(pinocchio against the paper's Lagrangian formulation); if the native FMUs are built (``make
native``), their rows (``verification.native_bench``: the compiled floor, the native FMUs
through our master with a per-call breakdown, in libcosim); unless ``--quick``, what users run
on each build (the default command line run, every output to CSV, and the six-case study end to
end), memory against run length, and communication step against wall time and accuracy. Prints
tables and writes ``results/bench.json`` and the same tables as Markdown, with the date, the
machine and the command, in ``docs/measurements.md`` (``--table``; beside ``--out`` for any
other ``--out``): the one place the docs take measured times from. Numbers, not assertions: nothing here fails on slowness.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from spacerobot import config as cfg
from spacerobot import robot
from spacerobot.dynamics import RobotDynamics
from spacerobot.simulation import simulate

from cosim import CoSimulation
from cosim.recorder import MemoryRecorder, atomic_write_text
from cosim.ssd import read_system_description
from spacerobot.variants import closed_loop
from campaigns import metrics

from .timing import CASE, FLOOR_RECORD, TimedCoSimulation, libcosim, master, stopwatch

ROOT = Path(__file__).resolve().parent.parent


# -- 1-3: the three ways of running ---------------------------------------------------------
def floor(stop: float, step: float) -> float:
    """Wall seconds of the monolithic loop."""
    return stopwatch(simulate, closed_loop(CASE), stop, step)[0]


# -- 4: where the master's time goes ---------------------------------------------------------
def breakdown(ssp: Path, stop: float, step: float) -> dict:
    """Seconds per (FMU, call kind) and the master's own overhead, for one run."""
    sim = TimedCoSimulation(read_system_description(ssp, CASE), record=FLOOR_RECORD)
    wall, _ = stopwatch(sim.run, stop=stop, step=step, recorder=MemoryRecorder())
    calls = {f"{k[0]}.{k[1]}": v for k, v in sorted(sim.times.items())}
    return {"wall_s": wall, "calls_s": calls, "overhead_s": wall - sum(calls.values())}


# -- 5: the dynamics, call by call ----------------------------------------------------------
def per_call(repeats: int = 2000) -> dict:
    """Microseconds per call: mass matrix, bias forces, forward dynamics; pinocchio against the
    paper's Lagrangian formulation (verification/lagrangian_oracle.py, complex-step Christoffel)."""
    from . import lagrangian_oracle as oracle

    desc = robot.nominal()
    dyn = RobotDynamics(desc)
    rng = np.random.default_rng(0)
    q, qd, tau = rng.normal(size=9) * 0.3, rng.normal(size=9), rng.normal(size=9)

    def lagrange_fd():
        h = oracle.mass_matrix(desc, q)
        return np.linalg.solve(h, tau - oracle.christoffel_c(desc, q, qd) @ qd)

    runtime = {"mass_matrix": lambda: dyn.mass_matrix(q),
               "bias_forces": lambda: dyn.bias_forces(q, qd),
               "forward_dynamics": lambda: dyn.forward_dynamics(q, qd, tau)}
    lagrange = {"mass_matrix": lambda: oracle.mass_matrix(desc, q),
                "bias_forces": lambda: oracle.christoffel_c(desc, q, qd) @ qd,
                "forward_dynamics": lagrange_fd}
    out = {}
    for key in runtime:
        out[key] = {"pinocchio_us": _per_call_us(runtime[key], repeats),
                    "lagrangian_us": _per_call_us(lagrange[key], max(20, repeats // 100))}
    return out


def _per_call_us(f, repeats: int) -> float:
    f()
    tic = time.perf_counter()
    for _ in range(repeats):
        f()
    return (time.perf_counter() - tic) / repeats * 1e6


# -- 6: what users run: the default command line run and the six-case study ---------------
#: Runs of each "what users run" row (the least wall time is reported).
USERS_REPEAT = 2


def child(command: list[str]) -> tuple[float, float]:
    """(wall, CPU) seconds of ``command`` in a child process (CPU: the child and the processes
    it waited for, user + system), run from the project root with its output discarded."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    tic = time.perf_counter()
    subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - tic
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def study(ssp: Path, *options: str) -> tuple[float, float]:
    """(wall, CPU) seconds of ``python -m study`` (six cases, default horizon, all cores), with
    ``options`` (e.g. ``--no-figures``)."""
    with tempfile.TemporaryDirectory() as out:
        return child([sys.executable, "-m", "study", "--ssp", str(ssp), "--out", out,
                      "--no-progress", *options])


def cli_run(ssp: Path, stop: float) -> tuple[float, float]:
    """(wall, CPU) seconds of ``python -m cosim run SSP --stop STOP`` as a user types it (its
    default: every output of every FMU to CSV)."""
    with tempfile.TemporaryDirectory() as out:
        return child([sys.executable, "-m", "cosim", "run", str(ssp), "--stop", repr(stop),
                      "--out", out])


def users(builds: dict[str, Path], stop: float, repeat: int = 2) -> dict:
    """``{build: {"cli": (wall, CPU), "study": (wall, CPU), "numbers": (wall, CPU)}}`` for each
    SSP of ``builds`` ("numbers": the study with ``--no-figures``), each the run of least wall
    time of ``repeat``."""
    def best(f, *args):
        return min((f(*args) for _ in range(repeat)), key=lambda r: r[0])
    return {name: {"cli": best(cli_run, ssp, stop), "study": best(study, ssp),
                   "numbers": best(study, ssp, "--no-figures")}
            for name, ssp in builds.items()}


# -- 7: memory against run length -------------------------------------------------------------
_MEMORY_CHILD = """
import resource, sys
from cosim import CoSimulation
from cosim.recorder import CsvRecorder
from cosim.ssd import read_system_description
sim = CoSimulation(read_system_description(sys.argv[1], "fsmc-nominal"))
sim.run(stop=float(sys.argv[2]), recorder=CsvRecorder(sys.argv[3]))
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def memory(ssp: Path, stops=(2.0, 20.0)) -> dict:
    """Peak resident memory (MiB) of a CSV-recording run for each horizon, in fresh processes."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for stop in stops:
            proc = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, str(ssp), str(stop),
                                   os.path.join(tmp, "m.csv")], check=True, cwd=ROOT,
                                  capture_output=True, text=True)
            out[f"{stop:g}s"] = int(proc.stdout.split()[-1]) / 1024
    return out


# -- 8: accuracy against cost ----------------------------------------------------------------
def step_study(ssp: Path, stop: float, steps_ms=(0.1, 0.5, 1, 2, 5, 10)) -> list[dict]:
    """Wall time, final-state and ITAE deviation from the finest step, per step size."""
    keys = [f"Plant.q.{c}" for c in cfg.COORDINATES]
    des = [f"Trajectory.q_des.{c}" for c in cfg.COORDINATES]
    runs = {}
    for h in steps_ms:
        sim = CoSimulation(read_system_description(ssp, CASE), record=keys + des)
        wall, rec = stopwatch(sim.run, stop=stop, step=h * 1e-3, recorder=MemoryRecorder())
        r = rec.result()
        error = np.column_stack([r[f"Trajectory.q_des.{c}"] - r[f"Plant.q.{c}"]
                                 for c in cfg.COORDINATES])
        itae = metrics.itae(r["time"], error)
        runs[h] = (wall, np.array([r[k][-1] for k in keys]), itae)
    ref = runs[min(steps_ms)]
    return [{"step_ms": h, "wall_s": w, "final_state_dev": float(np.abs(x - ref[1]).max()),
             "itae_rel_dev": float(np.abs(i / ref[2] - 1).max())}
            for h, (w, x, i) in runs.items()]


# -- report ----------------------------------------------------------------------------------
def _table(rows, header) -> str:
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    line = lambda cells: "  ".join(str(c).rjust(w) for c, w in zip(cells, widths))  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


class Sections:
    """The tables of one invocation, printed as they come and kept for ``markdown``."""

    def __init__(self):
        self.items: list[tuple[str, list, list | None]] = []

    def table(self, title: str, rows, header) -> None:
        print(f"\n{title}\n")
        print(_table(rows, header))
        self.items.append((title, [list(map(str, r)) for r in rows], list(header)))

    def text(self, title: str, text: str) -> None:
        print(f"\n{title}\n")
        print(text)
        self.items.append((title, text.splitlines(), None))


def machine() -> dict:
    """What the numbers were measured on: host, OS, CPU model, cores, Python."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpus": os.cpu_count(), "python": sys.version.split()[0], "cpu": cpu,
            "platform": platform.platform()}


def markdown(sections: Sections, res: dict, command: str) -> str:
    """docs/measurements.md: every table of the invocation, with when, where and how."""
    m = res["machine"]
    load = res.get("load_average", {})
    out = ["# Measurements", "",
           "<!-- generated by verification/bench.py (`make bench`): do not edit by hand -->", "",
           "Written by `make bench`; every other document takes its measured times from here "
           "and says only what is measured. Compare rows of one table, not tables of different "
           "invocations: the machine's speed varies with its load.", "",
           f"- date: {res['date']}",
           f"- machine: {m['cpu']}, {m['cpus']} logical CPUs, {m['platform']}, Python "
           f"{m['python']}",
           f"- load average (1 min) at the start and the end: "
           f"{load.get('start', 'n/a')} and {load.get('end', 'n/a')}",
           f"- command: `{command}`", ""]
    def cells(values):
        return "| " + " | ".join(str(v).replace("|", "\\|") for v in values) + " |"

    for title, rows, header in sections.items:
        out += [f"## {title}", ""]
        if header is None:
            out += ["```", *rows, "```", ""]
            continue
        out += [cells(header), "|" + "---|" * len(header)]
        out += [cells(r) for r in rows] + [""]
    return "\n".join(out)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m verification.bench", description=__doc__.split("\n")[0])
    parser.add_argument("--ssp", type=Path, default=ROOT / "build" / "SpaceRobot.ssp")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench.json")
    parser.add_argument("--stop", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs of the floor and the master; the best is reported")
    parser.add_argument("--native", type=Path, default=ROOT / "build" / "native",
                        help="folder of the native FMUs (make native); their rows if built")
    parser.add_argument("--quick", action="store_true",
                        help="skip the study, memory and step-size sections")
    parser.add_argument("--table", type=Path,
                        help="the tables as Markdown with date, machine and command (default: "
                             "docs/measurements.md for the default --out, results/bench.json "
                             "as `make bench` writes it; else beside --out, .md)")
    return parser


def _wall_times(args, res: dict, sections: Sections, n: int) -> None:
    """The floor, our master and libcosim on the same case: wall time, real-time factor."""
    stop, step = args.stop, args.step
    # best of N: the least disturbed run is the best estimate of the cost itself
    res["repeat"] = args.repeat
    res["floor_s"] = min(floor(stop, step) for _ in range(args.repeat))
    res["master_s"] = min(master(args.ssp, stop, step) for _ in range(args.repeat))
    res["libcosim_s"] = libcosim(args.ssp, stop, step)
    rows = []
    for label, key in (("physics floor (no FMI)", "floor_s"), ("our master (fmpy)", "master_s"),
                       ("libcosim", "libcosim_s")):
        wall = res[key]
        if wall is None:
            rows.append([label, "n/a", "", "", ""])
            continue
        rows.append([label, f"{wall:.2f}", f"{stop / wall:.1f}", f"{wall / n * 1e6:.0f}",
                     f"{wall / res['floor_s']:.2f}"])
    sections.table(f"The three ways of running: {stop:g} s simulated at {step * 1e3:g} ms "
                   f"({n} steps), case {CASE}, best of {args.repeat} (libcosim: 1 run)",
                   rows, ["run", "wall [s]", "real-time factor", "us/step", "x floor"])


def _where_the_time_goes(args, res: dict, sections: Sections, n: int) -> None:
    """The master's time per FMU call kind, and the dynamics per call (pinocchio, Lagrangian)."""
    res["breakdown"] = breakdown(args.ssp, args.stop, args.step)
    b = res["breakdown"]
    rows = [[k, f"{v:.3f}", f"{v / n * 1e6:.1f}"] for k, v in b["calls_s"].items()]
    rows.append(["master overhead", f"{b['overhead_s']:.3f}", f"{b['overhead_s'] / n * 1e6:.1f}"])
    sections.table(f"Master time per FMU call kind (instrumented run, {b['wall_s']:.2f} s wall)",
                   rows, ["FMU.call", "total [s]", "us/step"])

    res["per_call"] = per_call()
    rows = [[k, f"{v['pinocchio_us']:.1f}", f"{v['lagrangian_us']:.0f}",
             f"{v['lagrangian_us'] / v['pinocchio_us']:.0f}"] for k, v in res["per_call"].items()]
    sections.table("Dynamics per call", rows,
                   ["quantity", "pinocchio [us]", "Lagrangian [us]", "ratio"])


def _native(args, res: dict, sections: Sections) -> Path | None:
    """The native FMUs' rows if they are built; their SSP (None: not built)."""
    stop, step = args.stop, args.step
    native_ssp = args.native / "SpaceRobot.ssp"
    if not ((args.native / "native_floor").is_file() and native_ssp.is_file()):
        print(f"\nnative FMUs: not built in {args.native} (make native); no native rows")
        return None
    from . import native_bench
    res["native"] = native_bench.measure(args.native, None, stop, step, args.repeat)
    sections.text("Native FMUs (docs/fmus.md, \"The native FMUs\")",
                  native_bench.report(res["native"]))
    if (args.native / "native_robot_floor").is_file():
        res["native_robots"] = native_bench.measure_robots(args.native, stop, step,
                                                           args.repeat)
        sections.text("Native FMUs of any robot: UR5 and two UR5 arms against their floor",
                      native_bench.report_robots(res["native_robots"], stop, step))
    return native_ssp


def _what_users_run(args, res: dict, sections: Sections, native_ssp: Path | None) -> None:
    """The command lines users run (CLI, study), peak memory, and accuracy against cost."""
    stop = args.stop
    builds = {"pythonfmu": args.ssp, **({"native": native_ssp} if native_ssp else {})}
    res["users"] = users(builds, stop, USERS_REPEAT)
    res["study_s"] = res["users"]["pythonfmu"]["study"][0]
    rows = [[f"{name}: python -m cosim run SSP --stop {stop:g} (every output to CSV)",
             f"{u['cli'][0]:.2f}", f"{u['cli'][1]:.2f}"] for name, u in res["users"].items()]
    rows += [[f"{name}: python -m study (six cases, end to end)", f"{u['study'][0]:.2f}",
              f"{u['study'][1]:.2f}"] for name, u in res["users"].items()]
    rows += [[f"{name}: python -m study --no-figures (runs, tables, report)",
              f"{u['numbers'][0]:.2f}", f"{u['numbers'][1]:.2f}"]
             for name, u in res["users"].items()]
    sections.table(f"What users run (a child process each, best of {USERS_REPEAT}; CPU: "
                   "user + system of it and its pool)", rows, ["run", "wall [s]", "CPU [s]"])
    res["memory_mib"] = memory(args.ssp)
    sections.table("Peak resident memory of a CSV-recording run (fsmc-nominal)",
                   [[k, f"{v:.0f}"] for k, v in res["memory_mib"].items()],
                   ["simulated", "MiB"])
    res["step_study"] = step_study(args.ssp, stop)
    rows = [[r["step_ms"], f"{r['wall_s']:.2f}", f"{r['final_state_dev']:.2e}",
             f"{r['itae_rel_dev']:.2e}"] for r in res["step_study"]]
    sections.table(f"Accuracy against cost ({CASE}, {stop:g} s; deviation from the 0.1 ms run)",
                   rows, ["step [ms]", "wall [s]", "max |q(T) - q_ref(T)|",
                          "max ITAE rel. dev."])


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.table is None:  # a test's or a trial's numbers never overwrite the docs' table
        default = (ROOT / "results" / "bench.json").resolve()
        args.table = (ROOT / "docs" / "measurements.md" if args.out.resolve() == default
                      else args.out.with_suffix(".md"))
    command = "python -m verification.bench " + " ".join(
        sys.argv[1:] if argv is None else argv)
    n = int(round(args.stop / args.step))
    sections = Sections()
    res: dict = {"machine": machine(), "stop_s": args.stop, "step_s": args.step,
                 "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                 "load_average": {"start": round(os.getloadavg()[0], 2)}}
    _wall_times(args, res, sections, n)
    _where_the_time_goes(args, res, sections, n)
    native_ssp = _native(args, res, sections)
    if not args.quick:
        _what_users_run(args, res, sections, native_ssp)
    res["load_average"]["end"] = round(os.getloadavg()[0], 2)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(res, indent=2) + "\n")
    args.table.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.table, markdown(sections, res, command) + "\n")
    print(f"\n-> {args.out}, {args.table}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
