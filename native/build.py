"""Build the native (C++) FMUs and their SSP into build/native/ (``make native``).

    python native/build.py [--python-fmus build] [--out build/native] [--jobs 2]
                           [--base chain|spherical] [--collection small|default]
                           [--pinocchio headers|shared] [--only Plant ...]

1. the pythonfmu FMUs (``build/<Model>.fmu``, built by ``build_fmus.py`` if missing) give each
   native FMU its interface: ``native/generate.py`` writes ``gen/<Model>/modelDescription.xml``
   and ``model_variables.hpp``;
2. CMake builds ``<Model>.so`` from ``native/`` (pinocchio, boost and Eigen headers from the
   ``pin`` and ``cmeel-eigen`` wheels: ``<site-packages>/cmeel.prefix``);
3. each FMU is zipped reproducibly: modelDescription.xml, binaries/linux64/<Model>.so, sources/
   (this CMakeLists.txt, the C++ sources, the FMI headers and the generated table);
4. ``SpaceRobot.ssp`` is ``build/SpaceRobot.ssp`` with its ``resources/<Model>.fmu`` replaced by
   the native FMUs (same names, so the system description and parameter sets are unchanged).

The heavy part is the one pinocchio translation unit (about 1.5 minutes and 1.5 GB with the
default options); CMake rebuilds only what changed. Without a C++ compiler the script stops
with one line saying so.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import generate  # noqa: E402

MODELS = ("Plant", "Controller", "Trajectory", "Disturbance")
FIXED_ZIP_TIME = (2020, 1, 1, 0, 0, 0)
SOURCE_DIRS = ("src", "include", "floor", "cmake")


class BuildError(RuntimeError):
    """The native build cannot run here (no compiler, no headers); the message says why."""


def compiler() -> str:
    """The C++ compiler to use ($CXX, else c++ / g++ / clang++), or BuildError."""
    for name in filter(None, (os.environ.get("CXX"), "c++", "g++", "clang++")):
        path = shutil.which(name)
        if path:
            return path
    raise BuildError("no C++ compiler found (set CXX or install g++): the native FMUs cannot be built")


def prefix() -> Path:
    """The cmeel prefix of the pin wheel (pinocchio and boost headers; Eigen from cmeel-eigen)."""
    site = Path(sysconfig.get_paths()["purelib"])
    found = site / "cmeel.prefix"
    if not (found / "include" / "pinocchio").is_dir():
        raise BuildError(f"no pinocchio headers under {found}: pip install pin")
    if not (found / "include" / "eigen3" / "Eigen").is_dir():
        raise BuildError(f"no Eigen headers under {found}: pip install cmeel-eigen")
    return found


def source_files() -> list[Path]:
    files = [HERE / "CMakeLists.txt", HERE / "generate.py"]
    for folder in SOURCE_DIRS:
        files += sorted(p for p in (HERE / folder).rglob("*") if p.is_file())
    return files


def sources_hash(options: dict) -> str:
    """SHA-256 of the native sources and the build options (part of each FMU's GUID)."""
    digest = hashlib.sha256(repr(sorted(options.items())).encode())
    for path in source_files():
        digest.update(str(path.relative_to(HERE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def python_fmus(folder: Path, models) -> dict[str, Path]:
    """The pythonfmu twins, built with build_fmus.py if any is missing."""
    paths = {m: folder / f"{m}.fmu" for m in models}
    missing = [m for m, p in paths.items() if not p.is_file()]
    if missing:
        cmd = [sys.executable, str(ROOT / "build_fmus.py"), "--out", str(folder)]
        for m in missing:
            cmd += ["--only", m]
        subprocess.run(cmd, check=True, cwd=ROOT)
    return paths


def cmake_build(out: Path, options: dict, models, jobs: int) -> Path:
    """Configure and build with CMake in out/cmake; return the folder with <Model>.so."""
    cxx = compiler()
    cmake = shutil.which("cmake")
    if cmake is None:
        raise BuildError("cmake not found: the native FMUs cannot be built (apt-get install cmake)")
    work = out / "cmake"
    definitions = {
        "CMAKE_CXX_COMPILER": cxx, "CMAKE_BUILD_TYPE": "Release", "NATIVE_PREFIX": str(prefix()),
        "NATIVE_GEN_DIR": str(out / "gen"), "NATIVE_MODELS": ";".join(models),
        "NATIVE_SMALL_COLLECTION": "ON" if options["collection"] == "small" else "OFF",
        "NATIVE_BASE_SPHERICAL": "ON" if options["base"] == "spherical" else "OFF",
        "NATIVE_PINOCCHIO": options["pinocchio"],
    }
    subprocess.run([cmake, "-S", str(HERE), "-B", str(work), "-G", "Unix Makefiles"]
                   + [f"-D{k}={v}" for k, v in definitions.items()], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([cmake, "--build", str(work), "--parallel", str(jobs), "--target",
                    *models, "native_floor"], check=True)
    return work


def _zip(path: Path, entries: list[tuple[str, bytes, int]]) -> None:
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data, mode in sorted(entries):
            info = zipfile.ZipInfo(name, FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = mode << 16
            z.writestr(info, data)
    tmp.replace(path)


def strip(binary: Path) -> bytes:
    """The stripped bytes of a shared library (unstripped if strip is missing)."""
    tool = shutil.which("strip")
    if tool is None:
        return binary.read_bytes()
    stripped = binary.with_suffix(".stripped")
    subprocess.run([tool, "--strip-unneeded", "-o", str(stripped), str(binary)], check=True)
    return stripped.read_bytes()


def package(model: str, out: Path, work: Path, bundled: list[Path]) -> Path:
    """Zip one FMU: model description, binary (+ bundled libraries), sources."""
    gen = out / "gen" / model
    entries = [("modelDescription.xml", (gen / "modelDescription.xml").read_bytes(), 0o644),
               (f"binaries/linux64/{model}.so", strip(work / f"{model}.so"), 0o755)]
    for lib in bundled if model in ("Plant", "Controller") else []:  # the ones with pinocchio
        entries.append((f"binaries/linux64/{lib.name}", lib.read_bytes(), 0o755))
    for path in source_files():
        if path.name == "generate.py":
            continue
        entries.append((f"sources/{path.relative_to(HERE).as_posix()}", path.read_bytes(), 0o644))
    entries.append((f"sources/gen/{model}/model_variables.hpp", (gen / "model_variables.hpp").read_bytes(), 0o644))
    entries.append(("sources/README.md", SOURCES_README.format(model=model).encode(), 0o644))
    fmu = out / f"{model}.fmu"
    _zip(fmu, entries)
    return fmu


SOURCES_README = """# Sources of the native {model} FMU

Rebuild `binaries/linux64/{model}.so` (pinocchio, boost and Eigen headers needed, for example
from `pip install pin cmeel-eigen`, which puts them under `<site-packages>/cmeel.prefix`):

    cmake -S sources -B build -DNATIVE_PREFIX=<site-packages>/cmeel.prefix \\
          -DNATIVE_GEN_DIR=$PWD/sources/gen -DNATIVE_MODELS={model}
    cmake --build build --target {model}

For `binaries/win64/{model}.dll`, cross-compiled on Linux with zig (`pip install ziglang`), add
`-DCMAKE_TOOLCHAIN_FILE=$PWD/sources/cmake/zig-x86_64-windows-gnu.cmake -DZIG=<site-packages>/ziglang/zig`
to the first command (or use a MinGW-w64 toolchain on Windows).

`gen/{model}/model_variables.hpp` is the variable table generated from the pythonfmu twin's
modelDescription.xml (native/generate.py in the space-robot-fmi repository).
"""


def shared_libraries(options: dict) -> list[Path]:
    """Libraries bundled next to the binary for NATIVE_PINOCCHIO=shared (found via $ORIGIN)."""
    if options["pinocchio"] != "shared":
        return []
    lib = prefix() / "lib"
    out = [lib / "libpinocchio_default.so", *sorted(lib.glob("libboost_serialization.so.*"))]
    for name in ("libstdc++.so.6", "libgcc_s.so.1"):  # libpinocchio_default.so needs them
        found = subprocess.run([compiler(), f"-print-file-name={name}"], capture_output=True,
                               text=True).stdout.strip()
        out.append(Path(found))
    return [p for p in out if p.is_file()]


def build_ssp(python_ssp: Path, out: Path, models) -> Path:
    """build/SpaceRobot.ssp with the FMUs replaced by the native ones (same entry names)."""
    entries = []
    with zipfile.ZipFile(python_ssp) as z:
        for info in z.infolist():
            if info.is_dir():
                continue
            data = z.read(info.filename)
            name = Path(info.filename).name
            if info.filename.startswith("resources/") and name.endswith(".fmu") \
                    and name[:-4] in models:
                data = (out / name).read_bytes()
            entries.append((info.filename, data, 0o644))
    ssp = out / "SpaceRobot.ssp"
    _zip(ssp, entries)
    return ssp


def build(python_dir: Path, out: Path, options: dict, models=MODELS, jobs: int = 2,
          ssp: bool = True) -> dict[str, Path]:
    """Everything above; return the built files by name."""
    out.mkdir(parents=True, exist_ok=True)
    twins = python_fmus(python_dir, models)
    digest = sources_hash(options)
    for model in models:
        info = generate.generate(twins[model], out / "gen" / model, digest)
        print(f"generated {model}: {info['variables']} variables, n = {info['joints']}")
    work = cmake_build(out, options, models, jobs)
    bundled = shared_libraries(options)
    built = {m: package(m, out, work, bundled) for m in models}
    floor = work / "native_floor"
    if floor.is_file():
        shutil.copy2(floor, out / "native_floor")
        built["floor"] = out / "native_floor"
    if ssp and set(models) == set(MODELS):
        built["ssp"] = build_ssp(python_dir / "SpaceRobot.ssp", out, models)
    for path in built.values():
        print(f"built {path}")
    return built


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python-fmus", type=Path, default=ROOT / "build",
                        help="folder of the pythonfmu FMUs and SpaceRobot.ssp")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "native")
    parser.add_argument("--jobs", type=int, default=2, help="parallel compile jobs (<= 2 here)")
    parser.add_argument("--base", choices=("chain", "spherical"), default="chain")
    parser.add_argument("--collection", choices=("small", "default"), default="small")
    parser.add_argument("--pinocchio", choices=("headers", "shared"), default="headers")
    parser.add_argument("--only", choices=MODELS, action="append", help="build only this FMU")
    args = parser.parse_args(argv)
    options = {"base": args.base, "collection": args.collection, "pinocchio": args.pinocchio}
    if args.pinocchio == "shared":
        options["collection"] = "default"
    try:
        build(args.python_fmus, args.out, options, tuple(args.only or MODELS), args.jobs)
    except BuildError as exc:
        print(f"native build: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
