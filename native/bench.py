"""Benchmark of the native FMUs, measured in one run (fsmc-nominal, 20 s at 1 ms).

    python native/bench.py [--native build/native] [--stop 20] [--step 0.001] [--repeat 3]
                           [--json results/native_bench.json]

1. the compiled floor: ``native_floor``, the same closed loop in C++ without FMI, built from the
   same sources as the FMUs (native/floor/floor.cpp);
2. the native FMUs through our master (``verification.bench.master``: set-up, run, recording the
   floor's variables, free), and where its time goes per FMU and call kind
   (``verification.bench.breakdown``), per call;
3. the native FMUs in libcosim (libcosimpy), if installed;
4. for scale, the pythonfmu FMUs through our master.

``measure()`` returns the numbers as a dict, for the project's benchmark to include. Wall clock,
best of ``repeat``: run it on a quiet machine.
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def floor(binary: Path, stop: float, step: float) -> float:
    """Wall seconds of the compiled floor (its own clock: the loop, not the process start)."""
    out = subprocess.run([str(binary), repr(stop), repr(step)], capture_output=True, text=True,
                         check=True).stdout
    return float(re.search(r"wall_s (\S+)", out).group(1))


def measure(native: Path = ROOT / "build" / "native", python_ssp: Path | None = ROOT / "build" /
            "SpaceRobot.ssp", stop: float = 20.0, step: float = 1e-3, repeat: int = 3) -> dict:
    """The numbers of the module docstring (seconds; per-call microseconds)."""
    from verification import bench

    ssp = native / "SpaceRobot.ssp"
    out: dict = {"stop_s": stop, "step_s": step, "steps": int(round(stop / step))}
    out["floor_s"] = min(floor(native / "native_floor", stop, step) for _ in range(repeat))
    out["master_s"] = min(bench.master(ssp, stop, step) for _ in range(repeat))
    out["master_over_floor"] = out["master_s"] / out["floor_s"]
    parts = bench.breakdown(ssp, stop, step)
    calls = out["steps"] + 1
    out["breakdown_s"] = parts["calls_s"]
    out["master_own_s"] = parts["overhead_s"]
    out["per_call_us"] = {k: v / calls * 1e6 for k, v in parts["calls_s"].items()}
    lc = bench.libcosim(ssp, stop, step)
    out["libcosim_s"] = None if lc is None else min(
        [lc] + [bench.libcosim(ssp, stop, step) for _ in range(repeat - 1)])
    if python_ssp is not None and python_ssp.is_file():
        out["python_fmus_master_s"] = bench.master(python_ssp, stop, step)
    return out


def report(r: dict) -> str:
    lines = [f"fsmc-nominal, {r['stop_s']:g} s at {r['step_s'] * 1e3:g} ms ({r['steps']} steps)",
             f"  compiled floor (C++, no FMI)         {r['floor_s']:8.3f} s",
             f"  native FMUs, our master              {r['master_s']:8.3f} s"
             f"  ({r['master_over_floor']:.2f} x floor)"]
    if r.get("libcosim_s") is not None:
        lines.append(f"  native FMUs, libcosim                {r['libcosim_s']:8.3f} s")
    if r.get("python_fmus_master_s") is not None:
        lines.append(f"  pythonfmu FMUs, our master           {r['python_fmus_master_s']:8.3f} s")
    lines.append("  our master's time per call (native FMUs):")
    for key, us in sorted(r["per_call_us"].items(), key=lambda kv: -kv[1]):
        lines.append(f"    {key:28s} {us:8.2f} us/step  ({r['breakdown_s'][key]:.3f} s)")
    lines.append(f"    {'master loop itself':28s} {r['master_own_s'] / (r['steps'] + 1) * 1e6:8.2f} "
                 f"us/step  ({r['master_own_s']:.3f} s)")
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
    print(report(r))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(r, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
