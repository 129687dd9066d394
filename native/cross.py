"""Cross-compile the native FMUs for win64 with PyPI's zig toolchain (``make native-win64``).

    python -m native.cross [--native build/native] [--out build/native-win64] [--jobs 1]
                           [--only Plant ...]

Opt-in, beside ``make native`` (which it does not change): needs ``pip install -e '.[cross]'``
(the ``ziglang`` wheel: zig's clang, lld, MinGW-w64 headers and libc++ sources; nothing is
downloaded at build time).

1. every Linux FMU of ``build/native/`` (``make native``) is rebuilt from its own ``sources/``
   folder, unpacked into ``out/sources`` (the shared files must be equal in all four; the DLL,
   like the .so, holds no robot: it reads resources/native/ at fmi2Instantiate; files that did
   not change keep their time, so a second run compiles nothing);
2. CMake with ``sources/cmake/zig-x86_64-windows-gnu.cmake`` builds ``<Model>.dll``
   (x86_64-windows-gnu: MinGW-w64 + UCRT, libc++ linked in, -O2, the same sources and flags);
3. each DLL is read back (native/pe.py): its exports must be the FMI 2.0 functions, nothing
   else; its imports Windows system DLLs only (KERNEL32 and the UCRT's api-ms-win-crt-*);
4. ``out/<Model>.fmu`` is the Linux FMU plus ``binaries/win64/<Model>.dll`` (one FMU, two
   platforms); ``out/SpaceRobot.ssp`` is build/SpaceRobot.ssp with these FMUs;
5. ``out/build-info.json``: compile time, peak memory of the build, sizes, zig version.

The first zig run of a machine also builds libc++ and the MinGW-w64 CRT for the target into
zig's cache (about 3 minutes here); later runs reuse it.
"""
from __future__ import annotations

import argparse
import fnmatch
import json
import re
import resource
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

from native import build, pe

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

MODELS = build.MODELS
TARGET = "x86_64-windows-gnu"
TOOLCHAIN = "cmake/zig-x86_64-windows-gnu.cmake"  # inside sources/
#: DLLs a Windows 10+ (or a Windows 7-8.1 with the UCRT update) always has
SYSTEM_DLLS = ("kernel32.dll", "ntdll.dll", "api-ms-win-crt-*-l1-1-0.dll", "ucrtbase.dll")


class CrossError(build.BuildError):
    """The cross build cannot run or its result is wrong; the message says why."""


def zig() -> Path:
    """The zig executable of the ``ziglang`` wheel, or CrossError."""
    try:
        import ziglang
    except ImportError:
        raise CrossError("ziglang is not installed: pip install -e '.[cross]' "
                         "(or pip install 'ziglang>=0.13,<0.18')") from None
    path = Path(ziglang.__file__).resolve().parent / ("zig.exe" if sys.platform == "win32" else "zig")
    if not path.is_file():
        raise CrossError(f"the ziglang wheel has no zig executable at {path}")
    return path


def zig_version() -> str:
    return subprocess.run([str(zig()), "version"], capture_output=True, text=True,
                          check=True).stdout.strip()


def fmi2_functions() -> tuple[str, ...]:
    """The FMI 2.0 functions of a co-simulation FMU, sorted: the header's FMI2_Export
    declarations outside its "Functions for FMI2 for Model Exchange" section."""
    text = (HERE / "include" / "fmi2" / "fmi2Functions.h").read_text()
    names, section = [], ""
    for line in text.splitlines():
        heading = re.match(r"Functions for FMI2 for (.+)", line.strip())
        if heading:
            section = heading.group(1)
        found = re.search(r"FMI2_Export\s+\w+TYPE\s+(fmi2\w+)\s*;", line)
        if found and section != "Model Exchange":
            names.append(found.group(1))
    return tuple(sorted(names))


def is_system_dll(name: str) -> bool:
    return any(fnmatch.fnmatch(name.lower(), pattern) for pattern in SYSTEM_DLLS)


def check_dll(path: Path) -> list[str]:
    """What is wrong with a built FMU DLL (empty: x86-64 DLL, exactly the FMI 2.0 functions
    exported, only system DLLs imported)."""
    image = pe.read(path)
    problems = []
    if image.machine != "x86-64" or not image.is_dll or not image.pe32_plus:
        problems.append(f"{path.name}: {image.machine} {'DLL' if image.is_dll else 'EXE'}, "
                        "expected an x86-64 PE32+ DLL")
    expected = set(fmi2_functions())
    missing, extra = sorted(expected - set(image.exports)), sorted(set(image.exports) - expected)
    if missing:
        problems.append(f"{path.name}: FMI functions not exported: {', '.join(missing)}")
    if extra:
        problems.append(f"{path.name}: exports other than the FMI functions: {', '.join(extra[:10])}")
    foreign = [name for name in image.imports if not is_system_dll(name)]
    if foreign:
        problems.append(f"{path.name}: imports non-system DLLs: {', '.join(foreign)}")
    return problems


def unpack_sources(native: Path, out: Path, models) -> Path:
    """The FMUs' sources/ in out/sources (shared files checked equal across the FMUs)."""
    sources = out / "sources"
    seen: dict[str, bytes] = {}
    for model in models:
        fmu = native / f"{model}.fmu"
        if not fmu.is_file():
            raise CrossError(f"{fmu} missing: run `make native` first")
        with zipfile.ZipFile(fmu) as z:
            for name in z.namelist():
                if not name.startswith("sources/") or name.endswith("/"):
                    continue
                rel = name[len("sources/"):]
                data = z.read(name)
                if rel == "README.md":  # names its own model
                    continue
                if rel in seen and seen[rel] != data:
                    raise CrossError(f"sources/{rel} differs between the FMUs: rebuild with make native")
                seen[rel] = data
    if TOOLCHAIN not in seen:
        raise CrossError(f"the FMUs' sources/ have no {TOOLCHAIN}: rebuild them with make native")
    for rel, data in seen.items():  # unchanged files keep their time: CMake rebuilds what changed
        target = sources / rel
        if not target.is_file() or target.read_bytes() != data:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
    for path in sorted(sources.rglob("*"), reverse=True):
        if path.is_file() and path.relative_to(sources).as_posix() not in seen:
            path.unlink()
    return sources


def cmake_build(sources: Path, out: Path, models, jobs: int) -> tuple[Path, float, int]:
    """Configure and build the DLLs; return (build folder, seconds, peak child RSS in MiB)."""
    cmake = shutil.which("cmake")
    if cmake is None:
        raise CrossError("cmake not found (apt-get install cmake)")
    work = out / "cmake"
    definitions = {
        "CMAKE_TOOLCHAIN_FILE": str(sources / TOOLCHAIN), "ZIG": str(zig()),
        "CMAKE_BUILD_TYPE": "Release", "NATIVE_PREFIX": str(build.prefix()),
        "NATIVE_MODELS": ";".join(models),
    }
    start = time.perf_counter()
    subprocess.run([cmake, "-S", str(sources), "-B", str(work), "-G", "Unix Makefiles"]
                   + [f"-D{k}={v}" for k, v in definitions.items()], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([cmake, "--build", str(work), "--parallel", str(jobs), "--target", *models],
                   check=True)
    seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss // 1024
    return work, seconds, peak


def package(model: str, native: Path, out: Path, dll: Path) -> Path:
    """out/<Model>.fmu: the Linux FMU's entries plus binaries/win64/<Model>.dll."""
    entries = []
    with zipfile.ZipFile(native / f"{model}.fmu") as z:
        for info in z.infolist():
            if info.is_dir() or info.filename.startswith("binaries/win64/"):
                continue
            entries.append((info.filename, z.read(info.filename), (info.external_attr >> 16) or 0o644))
    entries.append((f"binaries/win64/{model}.dll", dll.read_bytes(), 0o755))
    fmu = out / f"{model}.fmu"
    build._zip(fmu, entries)
    return fmu


def cross(native: Path, out: Path, python_dir: Path, models=MODELS, jobs: int = 1) -> dict:
    """Everything above; return the build information (also written to out/build-info.json)."""
    out.mkdir(parents=True, exist_ok=True)
    sources = unpack_sources(native, out, models)
    work, seconds, peak = cmake_build(sources, out, models, jobs)
    problems = [p for m in models for p in check_dll(work / f"{m}.dll")]
    if problems:
        raise CrossError("; ".join(problems))
    info = {"target": TARGET, "zig": zig_version(), "jobs": jobs,
            "build_seconds": round(seconds, 1), "peak_rss_mib": peak, "models": {}}
    for model in models:
        dll = work / f"{model}.dll"
        image = pe.read(dll)
        fmu = package(model, native, out, dll)
        info["models"][model] = {"dll_bytes": dll.stat().st_size, "fmu_bytes": fmu.stat().st_size,
                                 "imports": list(image.imports), "exports": len(image.exports)}
        print(f"built {fmu} ({dll.stat().st_size} bytes DLL; imports {', '.join(image.imports)})")
    if set(models) == set(MODELS) and (python_dir / "SpaceRobot.ssp").is_file():
        ssp = build.build_ssp(python_dir / "SpaceRobot.ssp", out, models)
        print(f"built {ssp}")
    (out / "build-info.json").write_text(json.dumps(info, indent=2) + "\n")
    print(f"win64 build: {seconds:.0f} s with {jobs} job(s), peak memory {peak} MiB")
    return info


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--native", type=Path, default=ROOT / "build" / "native",
                        help="folder of the Linux native FMUs (make native)")
    parser.add_argument("--python-fmus", type=Path, default=ROOT / "build",
                        help="folder of build/SpaceRobot.ssp")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "native-win64")
    parser.add_argument("--jobs", type=int, default=1, help="parallel compile jobs")
    parser.add_argument("--only", choices=MODELS, action="append", help="build only this FMU")
    args = parser.parse_args(argv)
    try:
        cross(args.native, args.out, args.python_fmus, tuple(args.only or MODELS), args.jobs)
    except build.BuildError as exc:
        print(f"native win64 build: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
