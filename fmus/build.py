"""Build the four FMUs and the SSP into build/ (reproducibly: same sources, same bytes).

    python build_fmus.py [--out build] [--robot ROBOT.toml]     # or: python -m fmus.build

FMI 2.0 has no structural parameters, so the robot (and with it the number of joints n, the
variables and their names) is fixed when the FMUs are built: ``--robot FILE`` builds them, and
an SSP wiring them, for the robot file FILE (same format as spacerobot/data/robot.toml, any
n >= 1; its [task] section gives the blocks' defaults). The default is the paper's robot.

Each FMU ships its own copy of the core package ``spacerobot`` and of the FMI plumbing
``fmus/common``, renamed with the FMU's name and a hash of the sources (for example
``spacerobot_plant_1a2b3c4d``), and its slave script gets a unique module name too. Several
FMUs in one Python interpreter therefore never pick up each other's copies, even when they come
from different versions of this project. Only the imports of the slave script are rewritten;
the core uses relative imports.
"""
from __future__ import annotations

import argparse
import hashlib
import re
import shutil
import sys
import tempfile
import tomllib
import zipfile
from pathlib import Path

from pythonfmu import FmuBuilder

import spacerobot
from spacerobot import config, robot, urdf
from spacerobot.parameters import ParameterError

from . import system
from .common.embedded import wrap_script

HERE = Path(__file__).resolve().parent
CORE = Path(spacerobot.__file__).resolve().parent
COMMON = HERE / "common"
#: model identifier -> slave script. The FMU file is build/<identifier>.fmu.
FMUS = {
    "Plant": HERE / "plant" / "plant.py",
    "Controller": HERE / "controller" / "controller.py",
    "Trajectory": HERE / "trajectory" / "trajectory.py",
    "Disturbance": HERE / "disturbance" / "disturbance.py",
}
FIXED_ZIP_TIME = (2020, 1, 1, 0, 0, 0)
OPTIONS = dict(needsExecutionTool=False, canGetAndSetFMUstate=True, canSerializeFMUstate=True,
               canHandleVariableCommunicationStepSize=True)


def check_robot(robot_file: Path | None) -> robot.RobotDescription | None:
    """Load and check a robot file, its [task] included; raise ParameterError if invalid."""
    if robot_file is None:
        return None
    desc = robot.load(robot_file)
    config.PlantConfig(robot=desc), config.TrajectoryConfig(robot=desc)
    config.ControllerConfig(model=desc), config.DisturbanceConfig(robot=desc)
    return desc


def _sources(script: Path) -> list[Path]:
    files = [script]
    for folder in (CORE, COMMON):
        files += sorted(p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    return files


def source_hash(script: Path, robot_file: Path | None = None) -> str:
    """First 8 hex digits of the SHA-256 of everything an FMU ships (names and contents)."""
    digest = hashlib.sha256()
    for path in _sources(script):
        digest.update(str(path.relative_to(HERE.parent)).encode())
        digest.update(path.read_bytes())
    for path in _robot_files(robot_file):
        digest.update(path.read_bytes())
    return digest.hexdigest()[:8]


def _urdf_entries(robot_file: Path) -> list[str]:
    """The ``urdf = "..."`` values of a robot file, in file order ([arm] or each [[arms]])."""
    if Path(robot_file).suffix.lower() == ".urdf":
        return []
    with open(robot_file, "rb") as f:
        raw = tomllib.load(f)
    sections = ([raw["arm"]] if isinstance(raw.get("arm"), dict) else []) + [
        a for a in raw.get("arms", []) if isinstance(a, dict)]
    return [s["urdf"] for s in sections if isinstance(s.get("urdf"), str)]


def _robot_files(robot_file: Path | None) -> list[Path]:
    """The robot file and the URDFs it names (meshes are not needed); a URDF alone: itself."""
    if robot_file is None:
        return []
    urdfs = dict.fromkeys(urdf.resolve(u, Path(robot_file).parent) for u in _urdf_entries(robot_file))
    return [Path(robot_file)] + list(urdfs)


def _install_robot(robot_file: Path, data: Path) -> None:
    """Make ``robot_file`` the core copy's robot (data/robot.toml), its URDFs beside it
    (``arm.urdf``, ``arm2.urdf``, ... one per distinct file). A URDF alone becomes a robot file
    of one ``[arm]`` on the paper's base (``spacerobot.robot.load`` of a .urdf)."""
    robot_file = Path(robot_file)
    if robot_file.suffix.lower() == ".urdf":
        shutil.copyfile(robot_file, data / "arm.urdf")
        paper = robot.nominal()
        (data / "robot.toml").write_text(
            f"# {robot_file.name} on the paper's base (build_fmus.py --robot {robot_file.name})\n"
            f"[base]\nmass = {paper.base.mass!r}\ninertia = {list(paper.base.inertia)!r}\n"
            f"products = {list(paper.base.products)!r}\nmount = {list(paper.mount)!r}\n\n"
            '[arm]\nurdf = "arm.urdf"\n')
        return
    names: dict[str, str] = {}
    for entry in _urdf_entries(robot_file):
        source = urdf.resolve(entry, robot_file.parent)
        key = str(source.resolve())
        if key not in names:
            names[key] = "arm.urdf" if not names else f"arm{len(names) + 1}.urdf"
            shutil.copyfile(source, data / names[key])

    def local(match):
        return f'{match.group(1)}"{names[str(urdf.resolve(match.group(2), robot_file.parent).resolve())]}"'

    text = re.sub(r'^(\s*urdf\s*=\s*)"([^"]*)"', local, robot_file.read_text(), flags=re.M)
    (data / "robot.toml").write_text(text)


def _copy_package(src: Path, dest: Path) -> None:
    shutil.copytree(src, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


def stage(identifier: str, script: Path, staging: Path,
          robot_file: Path | None = None) -> tuple[Path, list[Path]]:
    """Write the renamed slave script and packages into ``staging``; return script and packages.
    With ``robot_file`` the core's copy carries that file as its robot (data/robot.toml)."""
    tag = f"{identifier.lower()}_{source_hash(script, robot_file)}"
    core_name, common_name = f"spacerobot_{tag}", f"fmucommon_{tag}"
    _copy_package(CORE, staging / core_name)
    if robot_file is not None:
        _install_robot(Path(robot_file), staging / core_name / "data")
    _copy_package(COMMON, staging / common_name)
    text = script.read_text()
    text = re.sub(r"^from fmus\.common(\.| )", rf"from {common_name}\1", text, flags=re.M)
    text = re.sub(r"^from spacerobot(\.| )", rf"from {core_name}\1", text, flags=re.M)
    if re.search(r"^(import|from) (spacerobot|fmus)\b", text, flags=re.M):
        raise SystemExit(f"{script}: unsupported import form of spacerobot/fmus")
    # the imports run under a guard for non-Python hosts (fmus/common/embedded.py)
    text = wrap_script(text, identifier, common_name)
    staged = staging / f"{identifier.lower()}_fmu_{tag}.py"
    staged.write_text(text)
    return staged, [staging / core_name, staging / common_name]


def normalize_zip(path: Path) -> None:
    """Rewrite a zip with sorted entries and fixed timestamps, so equal inputs give equal bytes."""
    with zipfile.ZipFile(path) as z:
        entries = sorted((i.filename, z.read(i.filename)) for i in z.infolist() if not i.is_dir())
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries:
            info = zipfile.ZipInfo(name, FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, data)
    tmp.replace(path)


def _forget_modules(names: list[str]) -> None:
    for module in [m for m in sys.modules if m.split(".")[0] in names]:
        del sys.modules[module]


def build_fmu(identifier: str, out: Path, robot_file: Path | None = None) -> Path:
    """Build ``out/<identifier>.fmu`` from its slave script (for the robot of ``robot_file``,
    default the paper's); return its path."""
    script = FMUS[identifier]
    with tempfile.TemporaryDirectory(prefix=f"build_{identifier}_") as tmp:
        staged, packages = stage(identifier, script, Path(tmp), robot_file)
        docs = script.parent / "doc"
        names = [staged.stem] + [p.name for p in packages]
        _forget_modules(names)  # a build earlier in this process may have left stale copies
        try:
            fmu = FmuBuilder.build_FMU(staged, dest=out / f"{identifier}.fmu",
                                       project_files=packages,
                                       documentation_folder=docs if docs.is_dir() else None,
                                       **OPTIONS)
        finally:
            _forget_modules(names)
    normalize_zip(Path(fmu))
    return Path(fmu)


def build_ssp(out: Path, robot_file: Path | None = None) -> Path:
    """Pack the system description, its variants and parameter sets (``fmus.system``; for the
    paper's robot the same bytes as the committed systems/SpaceRobot/) with the FMUs."""
    desc = check_robot(robot_file)
    ssp = out / "SpaceRobot.ssp"
    tmp = ssp.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for rel, data in sorted(system.render(desc=desc).items()):
            z.writestr(rel, data)
        for identifier in FMUS:
            z.write(out / f"{identifier}.fmu", f"resources/{identifier}.fmu")
    tmp.replace(ssp)
    normalize_zip(ssp)
    return ssp


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("build"), help="output folder")
    parser.add_argument("--only", choices=sorted(FMUS), action="append",
                        help="build only this FMU (repeatable); skips the SSP")
    parser.add_argument("--robot", type=Path,
                        help="robot file (TOML, as spacerobot/data/robot.toml: one arm or "
                             "several [[arms]]), or a URDF arm alone (mounted on the paper's "
                             "base); default: the paper's robot")
    args = parser.parse_args(argv)
    try:
        desc = check_robot(args.robot)
    except ParameterError as exc:
        print(f"error: --robot {args.robot}: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for identifier in args.only or FMUS:
        print(f"built {build_fmu(identifier, args.out, args.robot)}")
    if not args.only:
        print(f"built {build_ssp(args.out, args.robot)}")
    if desc is not None:
        print(f"robot {args.robot}: {desc.n_joints} joints, {len(desc.coordinates())} coordinates")
        trajectory = desc.task.get("trajectory", {})
        notes = config.default_manoeuvre(desc)[2]
        if notes and not {"q_start", "q_end"} <= set(trajectory):
            print(f"robot {args.robot}: the default manoeuvre (no q_start/q_end in [task]) moves "
                  f"these joints inside their limits: {'; '.join(notes)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
