"""Build the native (C++) FMUs and their SSP (``make native``: the paper's robot, build/native/).

    python -m native.build [--robot ROBOT.toml] [--python-fmus DIR] [--out DIR] [--jobs 2]
                           [--base chain|spherical] [--collection small|default]
                           [--pinocchio headers|shared] [--only Plant ...] [--cmake-dir DIR]

1. the pythonfmu FMUs (``<python-fmus>/<Model>.fmu``; with ``--robot`` built for that robot by
   ``build_fmus.py`` if missing or made for another robot; default folder: ``build`` without
   ``--robot``, ``<out>/python`` with it) give each native FMU its interface:
   ``native/generate.py`` writes ``gen/<Model>/modelDescription.xml`` and ``variables.txt``;
2. the robot each twin carries in its resources (``spacerobot.robot.load``) is lowered to the
   robot table (``spacerobot.robot_table``) and checked to rebuild the twin's pinocchio model
   exactly; a robot the table cannot serve is refused here, with one line naming the robot
   file, the element and the reason, and nothing is zipped;
3. CMake builds ``<Model>.so`` from ``native/`` into a shared folder (``build/native-cmake/``,
   one per build option set): the binaries do not depend on the robot (they read
   ``resources/native/variables.txt`` and ``robot.txt`` at fmi2Instantiate), so a second robot
   reuses them and nothing is recompiled;
4. each FMU is zipped reproducibly (modelDescription.xml, binaries/linux64/<Model>.so,
   resources/native/, sources/) and instantiated once with fmpy before it is kept;
5. ``SpaceRobot.ssp`` is the twins' SSP with its ``resources/<Model>.fmu`` replaced by the
   native FMUs (same names, so the system description and parameter sets are unchanged).

The heavy part is the one pinocchio translation unit (about 1.5 minutes and 1.5 GB with the
default options), compiled once. Without a C++ compiler the script stops with one line saying so.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from native import generate

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

MODELS = ("Plant", "Controller", "Trajectory", "Disturbance")
FIXED_ZIP_TIME = (2020, 1, 1, 0, 0, 0)
SOURCE_DIRS = ("src", "include", "floor", "cmake")


class BuildError(RuntimeError):
    """The native build cannot run here (no compiler, no headers) or cannot serve the robot;
    the message says why."""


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


def twin_robot(fmu: Path, source: str | None = None):
    """The robot a pythonfmu twin carries (resources/spacerobot_*/data/robot.toml, with its URDF),
    loaded with spacerobot.robot.load, and its robot table (checked); BuildError if the native
    build cannot serve it. ``source`` names the robot file in messages."""
    from spacerobot import robot as robot_module
    from spacerobot import robot_table
    from spacerobot.parameters import ParameterError

    with tempfile.TemporaryDirectory(prefix="native_robot_") as tmp, zipfile.ZipFile(fmu) as z:
        names = [n for n in z.namelist() if n.startswith("resources/spacerobot")
                 and "/data/" in n and n.endswith((".toml", ".urdf"))]
        files = [n for n in names if n.endswith("/data/robot.toml")]
        if len(files) != 1:
            raise BuildError(f"{fmu}: no robot file in its resources (resources/spacerobot_*/data/robot.toml)")
        folder = files[0].rsplit("/", 1)[0]
        for n in names:
            if n.startswith(folder + "/"):
                z.extract(n, tmp)
        where = source or f"{fmu}:{files[0]}"
        try:
            desc = robot_module.load(Path(tmp) / files[0])
            table = robot_table.check(desc, robot_table.robot_table(desc, where))
        except ParameterError as exc:
            text = str(exc).replace(str(Path(tmp) / folder), where)
            raise BuildError(text if text.startswith(where) else f"{where}: {text}") from None
    table["robot"] = where
    return desc, table


def _same_robot(a, b) -> bool:
    """Two descriptions of the same robot: the same robot table (the file paths aside) and the
    same [task] defaults."""
    from spacerobot import robot_table
    ta, tb = robot_table.robot_table(a, "-"), robot_table.robot_table(b, "-")
    return ta == tb and dict(a.task) == dict(b.task)


def python_fmus(folder: Path, models, robot_file: Path | None = None) -> dict[str, Path]:
    """The pythonfmu twins, built with build_fmus.py (for ``robot_file``) if any is missing or,
    with ``robot_file``, carries another robot."""
    paths = {m: folder / f"{m}.fmu" for m in models}
    missing = [m for m, p in paths.items() if not p.is_file()]
    if robot_file is not None:  # a bad robot file is said here, in its own words
        from spacerobot import robot as robot_module
        from spacerobot.parameters import ParameterError
        try:
            wanted = robot_module.load(robot_file)
        except ParameterError as exc:
            raise BuildError(str(exc)) from None
    if robot_file is not None and not missing:
        missing = [m for m in models
                   if not _same_robot(twin_robot(paths[m], str(robot_file))[0], wanted)]
    if missing:
        cmd = [sys.executable, str(ROOT / "build_fmus.py"), "--out", str(folder)]
        if robot_file is not None:
            cmd += ["--robot", str(Path(robot_file).resolve())]
        if set(missing) != set(MODELS):  # a full build writes the SSP too
            for m in missing:
                cmd += ["--only", m]
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError("the pythonfmu twins could not be built: "
                             + " ".join((proc.stderr or proc.stdout).strip().splitlines()[-1:]))
    return paths


def cmake_dir(options: dict) -> Path:
    """The shared CMake folder of one option set (the binaries serve every robot)."""
    return ROOT / "build" / "native-cmake" / "-".join(options[k] for k in sorted(options))


def cmake_build(work: Path, options: dict, models, jobs: int) -> Path:
    """Configure (once) and build with CMake in ``work``; return the folder with <Model>.so.
    After the first build of an option set this compiles nothing."""
    cxx = compiler()
    cmake = shutil.which("cmake")
    if cmake is None:
        raise BuildError("cmake not found: the native FMUs cannot be built (apt-get install cmake)")
    definitions = {
        "CMAKE_CXX_COMPILER": cxx, "CMAKE_BUILD_TYPE": "Release", "NATIVE_PREFIX": str(prefix()),
        "NATIVE_MODELS": ";".join(MODELS),
        "NATIVE_SMALL_COLLECTION": "ON" if options["collection"] == "small" else "OFF",
        "NATIVE_BASE_SPHERICAL": "ON" if options["base"] == "spherical" else "OFF",
        "NATIVE_PINOCCHIO": options["pinocchio"],
    }
    stamp = work / "native-definitions.json"
    # the definitions and the CMake file: a new target needs a new configure (cmake --build
    # regenerates only after it has looked for the target)
    wanted = json.dumps(definitions, sort_keys=True) + hashlib.sha256(
        (HERE / "CMakeLists.txt").read_bytes()).hexdigest()
    if not (work / "CMakeCache.txt").is_file() or not stamp.is_file() or stamp.read_text() != wanted:
        subprocess.run([cmake, "-S", str(HERE), "-B", str(work), "-G", "Unix Makefiles"]
                       + [f"-D{k}={v}" for k, v in definitions.items()], check=True,
                       stdout=subprocess.DEVNULL)
        stamp.write_text(wanted)
    proc = subprocess.run([cmake, "--build", str(work), "--parallel", str(jobs), "--target",
                           *models, "native_floor", "native_robot_floor"], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        sys.stdout.write(proc.stdout[-20000:])
        sys.stderr.write(proc.stderr[-20000:])
        raise subprocess.CalledProcessError(proc.returncode, proc.args)
    for line in proc.stdout.splitlines():
        if "Building CXX" in line or "Linking" in line:
            print(line.strip())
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


def package(model: str, out: Path, work: Path, bundled: list[Path], table: dict,
            stripped: dict | None = None) -> Path:
    """Zip one FMU: model description, binary (+ bundled libraries), resources/native/ (the
    variable table and the robot table), sources; instantiate it once before it is kept."""
    from spacerobot import robot_table

    gen = out / "gen" / model
    binary = stripped[model] if stripped is not None else strip(work / f"{model}.so")
    entries = [("modelDescription.xml", (gen / "modelDescription.xml").read_bytes(), 0o644),
               (f"binaries/linux64/{model}.so", binary, 0o755),
               ("resources/native/variables.txt", (gen / "variables.txt").read_bytes(), 0o644),
               ("resources/native/robot.txt", robot_table.to_text(table).encode(), 0o644),
               ("resources/native/robot.json",
                (json.dumps(table, indent=1) + "\n").encode(), 0o644)]
    for lib in bundled if model in ("Plant", "Controller") else []:  # the ones with pinocchio
        entries.append((f"binaries/linux64/{lib.name}", lib.read_bytes(), 0o755))
    for path in source_files():
        if path.name == "generate.py":
            continue
        entries.append((f"sources/{path.relative_to(HERE).as_posix()}", path.read_bytes(), 0o644))
    entries.append(("sources/README.md", SOURCES_README.format(model=model).encode(), 0o644))
    fmu = out / f"{model}.fmu"
    staged = out / f".{model}.staged.fmu"
    _zip(staged, entries)
    try:
        smoke_test(staged)
    except BuildError:
        staged.unlink()
        raise
    staged.replace(fmu)
    return fmu


def smoke_test(fmu: Path) -> None:
    """Instantiate the FMU with fmpy and take it through initialization (BuildError if it
    refuses): an FMU that fails at fmi2Instantiate is never handed out."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    folder = extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix="native_smoke_"))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="smoke")
    try:
        slave.instantiate(loggingOn=False)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.terminate()
        slave.freeInstance()
    except Exception as exc:  # noqa: BLE001 -- fmpy raises plain Exceptions
        raise BuildError(f"{fmu.name[1:-12] or fmu.name}: the built FMU fails in fmpy ({exc}); "
                         "it was not kept") from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)


SOURCES_README = """# Sources of the native {model} FMU

Rebuild `binaries/linux64/{model}.so` (pinocchio, boost and Eigen headers needed, for example
from `pip install pin cmeel-eigen`, which puts them under `<site-packages>/cmeel.prefix`):

    cmake -S sources -B build -DNATIVE_PREFIX=<site-packages>/cmeel.prefix -DNATIVE_MODELS={model}
    cmake --build build --target {model}

For `binaries/win64/{model}.dll`, cross-compiled on Linux with zig (`pip install ziglang`), add
`-DCMAKE_TOOLCHAIN_FILE=$PWD/sources/cmake/zig-x86_64-windows-gnu.cmake -DZIG=<site-packages>/ziglang/zig`
to the first command (or use a MinGW-w64 toolchain on Windows).

The binary holds no robot and no variable table: it reads `resources/native/variables.txt`
(generated from the pythonfmu twin's modelDescription.xml by native/generate.py in the
space-robot-fmi repository) and `resources/native/robot.txt` (the robot table,
spacerobot/robot_table.py; `robot.json` is the same table for people) at fmi2Instantiate.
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
          ssp: bool = True, robot_file: Path | None = None,
          work: Path | None = None) -> dict[str, Path]:
    """Everything above; return the built files by name. Raises BuildError (nothing zipped)
    for a robot the native build cannot serve."""
    twins = python_fmus(python_dir, models, robot_file)
    tables = {m: twin_robot(twins[m], None if robot_file is None else str(robot_file))[1]
              for m in models}  # refused here, before anything is compiled or zipped
    out.mkdir(parents=True, exist_ok=True)
    digest = sources_hash(options)
    for model in models:
        info = generate.generate(twins[model], out / "gen" / model, digest)
        print(f"generated {model}: {info['variables']} variables, "
              f"robot {tables[model]['robot']} ({len(tables[model]['joints'])} joints)")
    work = cmake_build(work or cmake_dir(options), options, models, jobs)
    bundled = shared_libraries(options)
    built = {m: package(m, out, work, bundled, tables[m]) for m in models}
    for name in ("native_floor", "native_robot_floor"):  # the compiled floors of make bench
        if (work / name).is_file():
            shutil.copy2(work / name, out / name)
            built[name] = out / name
    if ssp and set(models) == set(MODELS) and (python_dir / "SpaceRobot.ssp").is_file():
        built["ssp"] = build_ssp(python_dir / "SpaceRobot.ssp", out, models)
    for path in built.values():
        print(f"built {path}")
    return built


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", type=Path, help="robot file (TOML, as spacerobot/data/robot.toml; "
                        "default: the robot of the pythonfmu FMUs, the paper's)")
    parser.add_argument("--python-fmus", type=Path,
                        help="folder of the pythonfmu FMUs and SpaceRobot.ssp (default: build, "
                             "or OUT/python with --robot)")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "native")
    parser.add_argument("--jobs", type=int, default=2, help="parallel compile jobs (<= 2 here)")
    parser.add_argument("--base", choices=("chain", "spherical"), default="chain")
    parser.add_argument("--collection", choices=("small", "default"), default="small")
    parser.add_argument("--pinocchio", choices=("headers", "shared"), default="headers")
    parser.add_argument("--only", choices=MODELS, action="append", help="build only this FMU")
    parser.add_argument("--cmake-dir", type=Path,
                        help="CMake folder (default: build/native-cmake/<options>, shared by all robots)")
    args = parser.parse_args(argv)
    options = {"base": args.base, "collection": args.collection, "pinocchio": args.pinocchio}
    if args.pinocchio == "shared":
        options["collection"] = "default"
    python_dir = args.python_fmus or (args.out / "python" if args.robot else ROOT / "build")
    try:
        if args.robot is not None and not args.robot.is_file():
            raise BuildError(f"{args.robot}: no such robot file")
        build(python_dir, args.out, options, tuple(args.only or MODELS), args.jobs,
              robot_file=args.robot, work=args.cmake_dir)
    except BuildError as exc:
        print(f"native build: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
