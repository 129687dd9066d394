"""Benchmark of the native FMUs, measured in one run (fsmc-nominal, 20 s at 1 ms).

    python -m verification.native_bench [--native build/native] [--stop 20] [--step 0.001]
                                        [--repeat 3] [--json results/native_bench.json]

1. the compiled floor: ``native_floor``, the same closed loop in C++ without FMI, built from the
   same sources as the FMUs (native/floor/floor.cpp);
2. the native FMUs through our master (``verification.bench.master``: set-up, run, recording the
   floor's variables, free) with its compiled loop (``cosim.kernel``), and with its Python loop,
   and where the Python loop's CPU time goes per FMU and call kind (``cpu_breakdown``), per call;
3. the native FMUs in libcosim (libcosimpy), if installed;
4. for scale, the pythonfmu FMUs through our master.

``measure()`` returns the numbers as a dict; ``make bench`` (``verification.bench``) includes them. Wall clock,
best of ``repeat``; also the CPU time of each run (the FMUs run in the master's process, so on a
machine shared with other jobs the CPU time is the better estimate of a quiet machine's wall).
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

from . import timing as bench

ROOT = Path(__file__).resolve().parent.parent


def floor(binary: Path, stop: float, step: float) -> tuple[float, float]:
    """(wall, CPU) seconds of the compiled floor (its own clocks: the loop, not the start-up)."""
    out = subprocess.run([str(binary), repr(stop), repr(step)], capture_output=True, text=True,
                         check=True).stdout
    return (float(re.search(r"wall_s (\S+)", out).group(1)),
            float(re.search(r"cpu_s (\S+)", out).group(1)))


def _clocked(f, *args) -> tuple[float, float]:
    """(wall, CPU of this process) seconds of f(*args); the FMUs run in this process, so the CPU
    time is what the run costs even on a machine shared with other jobs."""
    cpu = time.process_time()
    wall = f(*args)
    return wall, time.process_time() - cpu


def _best(runs: list[tuple[float, float]]) -> tuple[float, float]:
    return min(r[0] for r in runs), min(r[1] for r in runs)


def cpu_breakdown(ssp: Path, stop: float, step: float) -> dict:
    """CPU seconds (this thread) per (FMU, call kind) and of the master loop around them, for
    one run: ``verification.bench``'s stopwatch with ``time.thread_time`` instead of the wall
    clock, so the split holds on a loaded machine. Reading the clock costs ~0.3 us a call."""
    from cosim.recorder import MemoryRecorder
    from cosim.ssd import read_system_description
    class CpuTimed(bench.TimedCoSimulation):  # the same stopwatch, counting CPU time
        clock = staticmethod(time.thread_time)

    sim = CpuTimed(read_system_description(ssp, bench.CASE), record=bench.FLOOR_RECORD)
    tic = time.thread_time()
    sim.run(stop=stop, step=step, recorder=MemoryRecorder())
    total = time.thread_time() - tic
    calls = {f"{k[0]}.{k[1]}": v for k, v in sorted(sim.times.items())}
    return {"cpu_s": total, "calls_s": calls, "overhead_s": total - sum(calls.values())}


def _loop_used(ssp: Path) -> str:
    """Which loop our master takes on ``ssp`` by default ("compiled" or "python")."""
    from cosim.recorder import MemoryRecorder
    from cosim.ssd import read_system_description
    sim = bench.CoSimulation(read_system_description(ssp, bench.CASE), record=bench.FLOOR_RECORD)
    return sim.run(stop=0.01, step=1e-3, recorder=MemoryRecorder()).status["loop"]


def measure(native: Path = ROOT / "build" / "native", python_ssp: Path | None = ROOT / "build" /
            "SpaceRobot.ssp", stop: float = 20.0, step: float = 1e-3, repeat: int = 3) -> dict:
    """The numbers of the module docstring (seconds; per-call microseconds)."""

    ssp = native / "SpaceRobot.ssp"
    out: dict = {"stop_s": stop, "step_s": step, "steps": int(round(stop / step))}
    out["floor_s"], out["floor_cpu_s"] = _best(
        [floor(native / "native_floor", stop, step) for _ in range(repeat)])
    out["master_s"], out["master_cpu_s"] = _best(
        [_clocked(bench.master, ssp, stop, step) for _ in range(repeat)])
    out["master_over_floor"] = out["master_s"] / out["floor_s"]
    out["master_over_floor_cpu"] = out["master_cpu_s"] / out["floor_cpu_s"]
    out["master_loop"] = _loop_used(ssp)
    out["python_loop_s"], out["python_loop_cpu_s"] = _best(
        [_clocked(bench.master, ssp, stop, step, "python") for _ in range(repeat)])
    parts = cpu_breakdown(ssp, stop, step)
    calls = out["steps"] + 1
    out["breakdown_cpu_s"] = parts["calls_s"]
    out["master_own_cpu_s"] = parts["overhead_s"]
    out["per_call_cpu_us"] = {k: v / calls * 1e6 for k, v in parts["calls_s"].items()}
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        out["libcosim_s"] = out["libcosim_cpu_s"] = None
    else:
        out["libcosim_s"], out["libcosim_cpu_s"] = _best(
            [_clocked(bench.libcosim, ssp, stop, step) for _ in range(repeat)])
    if python_ssp is not None and python_ssp.is_file():
        out["python_fmus_master_s"], out["python_fmus_master_cpu_s"] = _clocked(
            bench.master, python_ssp, stop, step)
    return out


#: the robots of the any-robot rows: (name, robot file relative to spacerobot/data/)
ROBOT_ROWS = (("ur5", None), ("dual_ur5", "dual_ur5.toml"))


def _robot_file(name: str, rel: str | None, folder: Path) -> Path | None:
    """The robot file of a row (UR5 alone: study.example's; both need example-robot-data)."""
    from spacerobot import urdf
    if not urdf.package_dirs():
        return None
    if rel is not None:
        return ROOT / "spacerobot" / "data" / rel
    from study.example import erd_robot_file
    return erd_robot_file(folder, name, tf=20.0)


def robot_floor(binary: Path, native: Path, stop: float, step: float, mode: str = "fsmc",
                work: Path | None = None) -> tuple[float, float, list[float]]:
    """(wall, CPU, final state) of ``native_robot_floor`` on the robot of the native FMUs in
    ``native`` (unzipped into ``work``): the variant's closed loop in C++ without FMI."""
    import tempfile
    import zipfile
    with tempfile.TemporaryDirectory(dir=work) as tmp:
        for model in ("Plant", "Controller", "Trajectory"):
            with zipfile.ZipFile(native / f"{model}.fmu") as z:
                z.extractall(Path(tmp) / model)
        out = subprocess.run([str(binary), tmp, repr(stop), repr(step), mode],
                             capture_output=True, text=True, check=True).stdout
    state = [float(m) for m in re.findall(r"^x\[\d+\] (\S+)$", out, flags=re.M)]
    return (float(re.search(r"wall_s (\S+)", out).group(1)),
            float(re.search(r"cpu_s (\S+)", out).group(1)), state)


def _master_any(ssp: Path, variant: str, stop: float, step: float, record: list[str]) -> float:
    """Wall seconds of our master on ``variant`` of ``ssp`` (set-up, run, recording ``record``)."""
    from cosim.recorder import MemoryRecorder
    from cosim.ssd import read_system_description

    def run():
        sim = bench.CoSimulation(read_system_description(ssp, variant), record=record)
        sim.run(stop=stop, step=step, recorder=MemoryRecorder())
    return bench.stopwatch(run)[0]


def measure_robots(native: Path = ROOT / "build" / "native", stop: float = 20.0,
                   step: float = 1e-3, repeat: int = 3,
                   work: Path = ROOT / "build" / "bench") -> dict:
    """Per robot of ROBOT_ROWS: its native FMUs (``python -m native.build --robot``, into
    ``work``), the compiled floor of the same robot and our master on its ``fsmc`` variant
    (recording q, qd, q_des, u: what the floor computes), wall and CPU, best of ``repeat``;
    the final states must agree bit for bit (else the row says so)."""
    from native import build as native_build
    from spacerobot import robot as robot_mod
    out = {}
    work.mkdir(parents=True, exist_ok=True)
    for name, rel in ROBOT_ROWS:
        robot_file = _robot_file(name, rel, work)
        if robot_file is None:
            out[name] = {"skipped": "example-robot-data is not installed"}
            continue
        folder = work / f"native-{name}"
        if native_build.main(["--robot", str(robot_file), "--out", str(folder)]) != 0:
            out[name] = {"skipped": "the native build refused the robot"}
            continue
        desc = robot_mod.load(robot_file)
        names = [c.name for c in desc.coordinates()]
        record = ([f"Plant.{g}.{c}" for g in ("q", "qd") for c in names]
                  + [f"Trajectory.q_des.{c}" for c in names]
                  + [f"Controller.u.{c.name}" for c in desc.channels()])
        floors = [robot_floor(native / "native_robot_floor", folder, stop, step, work=work)
                  for _ in range(repeat)]
        masters = [_clocked(_master_any, folder / "SpaceRobot.ssp", "fsmc", stop, step, record)
                   for _ in range(repeat)]
        row = {"nq": len(names)}
        row["floor_s"], row["floor_cpu_s"] = _best([f[:2] for f in floors])
        row["master_s"], row["master_cpu_s"] = _best(masters)
        row["master_over_floor"] = row["master_s"] / row["floor_s"]
        row["master_over_floor_cpu"] = row["master_cpu_s"] / row["floor_cpu_s"]
        import cosim
        r = cosim.simulate(folder / "SpaceRobot.ssp", variant="fsmc", stop=stop, step=step)
        final = [float(r[f"Plant.{g}.{c}"][-1]) for g in ("q", "qd") for c in names]
        row["floor_equals_master"] = final == floors[0][2]
        out[name] = row
    if "ur5" in out and "dual_ur5" in out and "master_s" in out["ur5"] \
            and "master_s" in out["dual_ur5"]:
        out["dual_over_single"] = out["dual_ur5"]["master_s"] / out["ur5"]["master_s"]
        out["dual_over_single_cpu"] = out["dual_ur5"]["master_cpu_s"] / out["ur5"]["master_cpu_s"]
    return out


def report_robots(r: dict, stop: float, step: float) -> str:
    lines = [f"any robot, native FMUs, fsmc, {stop:g} s at {step * 1e3:g} ms; best of the runs"]
    for name, row in r.items():
        if not isinstance(row, dict):
            continue
        if "skipped" in row:
            lines.append(f"  {name}: skipped ({row['skipped']})")
            continue
        lines.append(f"  {name} (nq {row['nq']}): floor wall {row['floor_s']:.3f} cpu "
                     f"{row['floor_cpu_s']:.3f}; our master wall {row['master_s']:.3f} cpu "
                     f"{row['master_cpu_s']:.3f} ({row['master_over_floor']:.2f} x floor wall, "
                     f"{row['master_over_floor_cpu']:.2f} x cpu); final state "
                     f"{'equal' if row['floor_equals_master'] else 'DIFFERENT'} bit for bit")
    if "dual_over_single" in r:
        lines.append(f"  dual UR5 / single UR5 through our master: {r['dual_over_single']:.2f} x "
                     f"wall, {r['dual_over_single_cpu']:.2f} x cpu")
    return "\n".join(lines)


def report(r: dict) -> str:
    lines = [f"fsmc-nominal, {r['stop_s']:g} s at {r['step_s'] * 1e3:g} ms ({r['steps']} steps); "
             "best of the runs, wall and CPU seconds",
             f"  compiled floor (C++, no FMI)   wall {r['floor_s']:8.3f}  cpu {r['floor_cpu_s']:8.3f}",
             f"  native FMUs, our master        wall {r['master_s']:8.3f}  cpu {r['master_cpu_s']:8.3f}"
             f"  ({r['master_over_floor']:.2f} x floor wall, {r['master_over_floor_cpu']:.2f} x cpu;"
             f" {r['master_loop']} loop)",
             f"  the same, Python loop          wall {r['python_loop_s']:8.3f}  cpu "
             f"{r['python_loop_cpu_s']:8.3f}  ({r['python_loop_s'] / r['floor_s']:.2f} x floor wall)"]
    if r.get("libcosim_s") is not None:
        lines.append(f"  native FMUs, libcosim          wall {r['libcosim_s']:8.3f}  cpu "
                     f"{r['libcosim_cpu_s']:8.3f}")
    if r.get("python_fmus_master_s") is not None:
        lines.append(f"  pythonfmu FMUs, our master     wall {r['python_fmus_master_s']:8.3f}  cpu "
                     f"{r['python_fmus_master_cpu_s']:8.3f}")
    lines.append("  our master's CPU time per call (native FMUs, Python loop, one run):")
    for key, us in sorted(r["per_call_cpu_us"].items(), key=lambda kv: -kv[1]):
        lines.append(f"    {key:28s} {us:8.2f} us/step  ({r['breakdown_cpu_s'][key]:.3f} s)")
    own = r["master_own_cpu_s"]
    lines.append(f"    {'master loop around them':28s} {own / (r['steps'] + 1) * 1e6:8.2f} "
                 f"us/step  ({own:.3f} s)")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--native", type=Path, default=ROOT / "build" / "native")
    parser.add_argument("--python-ssp", type=Path, default=ROOT / "build" / "SpaceRobot.ssp")
    parser.add_argument("--stop", type=float, default=20.0)
    parser.add_argument("--step", type=float, default=1e-3)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", type=Path, help="also write the numbers here")
    args = parser.parse_args(argv)
    r = measure(args.native, args.python_ssp, args.stop, args.step, args.repeat)
    r["robots"] = measure_robots(args.native, args.stop, args.step, args.repeat)
    print(report(r))
    print(report_robots(r["robots"], args.stop, args.step))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(r, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
