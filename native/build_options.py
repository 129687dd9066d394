"""Measure the native build options against each other (the table in docs/fmus.md).

    python -m native.build_options [--out build/native-options] [--stop 30]

For each option: a clean CMake build in its own folder; compile time and peak memory of the one
pinocchio translation unit (``/usr/bin/time -v``) and of the whole build; stripped FMU sizes and
what ``ldd`` lists; the compiled floor's wall time (fsmc-nominal, 20 s at 1 ms); and the largest
|native - pythonfmu| of the Plant's q and qd and of the Controller's u over the fsmc-nominal
closed loop through our master. Run it on a quiet machine: compile and run times are wall clock.
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
import zipfile
from pathlib import Path

from native import build as native_build

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

OPTIONS = {
    "headers-small": {"base": "chain", "collection": "small", "pinocchio": "headers"},
    "headers-default": {"base": "chain", "collection": "default", "pinocchio": "headers"},
    "shared-lib": {"base": "chain", "collection": "default", "pinocchio": "shared"},
    "headers-small-spherical": {"base": "spherical", "collection": "small", "pinocchio": "headers"},
}


def timed(cmd: list[str], cwd: Path | None = None) -> tuple[float, float, float]:
    """(wall s, peak resident GB, CPU s = user + system) of a command under /usr/bin/time -v.
    On a shared machine the CPU time is the better measure: wall time grows with the load."""
    proc = subprocess.run(["/usr/bin/time", "-v", *cmd], cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(proc.stdout[-2000:] + proc.stderr[-3000:])
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", proc.stderr).group(1)
    parts = [float(p) for p in wall.split(":")]
    seconds = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
    peak = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    cpu = sum(float(re.search(rf"{kind} time \(seconds\): (\S+)", proc.stderr).group(1))
              for kind in ("User", "System"))
    return seconds, peak / 1024 / 1024, cpu


def measure(name: str, options: dict, out: Path, stop: float) -> dict:
    folder = out / name
    row: dict = {"option": name, **options}
    # 1. the heavy translation unit alone (clean), then the rest
    work = folder / "cmake"
    if work.exists():
        subprocess.run(["rm", "-rf", str(work)], check=True)
    native_build.python_fmus(ROOT / "build", native_build.MODELS)
    digest = native_build.sources_hash(options)
    for model in native_build.MODELS:
        native_build.generate.generate(ROOT / "build" / f"{model}.fmu", folder / "gen" / model, digest)
    definitions = {
        "CMAKE_CXX_COMPILER": native_build.compiler(), "CMAKE_BUILD_TYPE": "Release", "NATIVE_PREFIX": str(native_build.prefix()),
        "NATIVE_SMALL_COLLECTION": "ON" if options["collection"] == "small" else "OFF",
        "NATIVE_BASE_SPHERICAL": "ON" if options["base"] == "spherical" else "OFF",
        "NATIVE_PINOCCHIO": options["pinocchio"]}
    subprocess.run(["cmake", "-S", str(HERE), "-B", str(work), "-G", "Unix Makefiles"]
                   + [f"-D{k}={v}" for k, v in definitions.items()], check=True,
                   stdout=subprocess.DEVNULL)
    row["dynamics_tu_s"], row["dynamics_tu_gb"], row["dynamics_tu_cpu_s"] = timed(
        ["cmake", "--build", str(work), "--target", "native_dynamics", "--parallel", "1"])
    tic = time.perf_counter()
    native_build.build(ROOT / "build", folder, options, jobs=2, work=work)
    row["rest_of_build_s"] = time.perf_counter() - tic  # the other TUs, generation, packaging
    # 2. sizes and dependencies
    sizes, needs = {}, set()
    for model in native_build.MODELS:
        fmu = folder / f"{model}.fmu"
        with zipfile.ZipFile(fmu) as z:
            binary = sum(i.file_size for i in z.infolist() if i.filename.startswith("binaries/"))
            z.extractall(folder / "x" / model)
        sizes[model] = {"fmu_kb": fmu.stat().st_size / 1024, "binaries_kb": binary / 1024}
        so = folder / "x" / model / "binaries" / "linux64" / f"{model}.so"
        ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True).stdout
        needs |= {line.split()[0] for line in ldd.splitlines() if "=>" in line or "ld-linux" in line}
    row["sizes"] = sizes
    row["ldd"] = sorted(needs)
    # 3. the compiled floor and equality through our master
    floor = subprocess.run([str(folder / "native_floor"), "20", "0.001"], capture_output=True,
                           text=True, check=True).stdout
    row["floor_20s_s"] = float(re.search(r"wall_s (\S+)", floor).group(1))
    row["floor_20s_cpu_s"] = float(re.search(r"cpu_s (\S+)", floor).group(1))
    import numpy as np

    import cosim
    native = cosim.simulate(folder / "SpaceRobot.ssp", variant="fsmc-nominal", stop=stop)
    python = cosim.simulate(ROOT / "build" / "SpaceRobot.ssp", variant="fsmc-nominal", stop=stop)
    for group in ("Plant.q.", "Plant.qd.", "Controller.u."):
        keys = [k for k in python if k.startswith(group)]
        row[f"max_diff_{group.split('.')[1]}"] = max(float(np.max(np.abs(native[k] - python[k])))
                                                    for k in keys)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "native-options")
    parser.add_argument("--stop", type=float, default=30.0)
    parser.add_argument("--only", choices=sorted(OPTIONS), action="append")
    args = parser.parse_args(argv)
    rows = []
    for name in args.only or OPTIONS:
        print(f"== {name}", flush=True)
        row = measure(name, OPTIONS[name], args.out, args.stop)
        print(json.dumps(row, indent=1), flush=True)
        rows.append(row)
    (args.out / "options.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
