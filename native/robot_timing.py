"""How long a new robot's native FMUs take once ``make native`` has run (docs/fmus.md).

    python -m native.robot_timing ROBOT.toml [--out build/robot-timing] [--repeat 3]

Times, wall clock and CPU (this process and its children), of the one command of README's
"Bring your own robot", ``python -m native.build --robot ROBOT.toml --out DIR``, twice:
from nothing (the pythonfmu twins are built first, by build_fmus.py) and with the twins already
there (generation, the robot table and its check, the reused binaries, zipping and the fmpy
smoke test of each FMU). Nothing is compiled in either: the binaries serve every robot; the
script fails if a compile happened. Prints one line per run; no test asserts a time.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed(cmd: list[str]) -> tuple[float, float, str]:
    """(wall s, CPU s of the children, stdout) of one command."""
    before = os.times()
    tic = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - tic
    after = os.times()
    if proc.returncode != 0:
        raise SystemExit(proc.stdout[-2000:] + proc.stderr[-2000:])
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    return wall, cpu, proc.stdout


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robot", type=Path)
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "robot-timing")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    cmd = [sys.executable, "-m", "native.build", "--robot", str(args.robot.resolve()),
           "--out", str(args.out), "--jobs", "2"]
    for k in range(args.repeat):
        for label in ("from nothing", "twins there"):
            if label == "from nothing" and args.out.exists():
                shutil.rmtree(args.out)
            wall, cpu, out = timed(cmd)
            if "Building CXX" in out:
                raise SystemExit("a compile happened: run `make native` first, then time again")
            print(f"{args.robot.name}: {label:12s} wall {wall:6.2f} s  cpu {cpu:6.2f} s  "
                  f"(python -m native.build --robot {args.robot} --out {args.out})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
