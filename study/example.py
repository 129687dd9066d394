"""Bring your own robot: build the FMUs for an arm on the paper's free-flying base, run FSMC and
SMC through the master, and write a short report with figures, an animated GIF of both runs and
an interactive 3D page (``viewer``; the URDF's visual meshes where the arm has them).

    python -m study.example --robot panda [--stop 6] [--tf 3] [--out results/example-panda]
    python -m study.example --robot ur5
    python -m study.example --robot dual-paper --stop 12   # two arms: the paper's future work
    python -m study.example --robot my_robot.toml

``panda`` and ``ur5`` are arms of the PyPI package example-robot-data, mounted on the paper's
base (Panda's two fingers locked at 0); their manoeuvre: base held at the origin, every joint
from 0 to 0.5 (rad or m) in ``--tf`` seconds, both ends clamped into the joint's URDF limits
(the console and the report name the joints clamped). ``dual-paper`` and ``dual-ur5`` are the
dual-arm presets of spacerobot/data/ (two paper arms, two UR5 arms), whose report adds a
section per arm (``study.arms``). A path is any robot file
(docs/architecture.md, README "Bring your own robot"): its manoeuvre is its [task] (``--tf`` is
refused, as for a preset: set ``[task.trajectory] tf`` in the file); a manoeuvre outside the
joint limits is
said. A ``--stop`` before the end of the manoeuvre is said in the console and the report.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import textwrap
import time
from pathlib import Path

import numpy as np

#: name -> (URDF below example-robot-data's robots folder, end-effector frame, locked joints)
ERD_ARMS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0", ()),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp",
              ("panda_finger_joint1", "panda_finger_joint2")),
}
#: name -> robot file of the presets checked in (spacerobot/data/): the dual-arm robots
PRESETS = {"dual-paper": "dual_paper.toml", "dual-ur5": "dual_ur5.toml"}
DEFAULT_TF = 3.0


def preset_file(name: str) -> Path:
    """The robot file of preset ``name`` (PRESETS)."""
    from spacerobot import robot

    return Path(robot.__file__).resolve().parent / "data" / PRESETS[name]


def known_robots() -> str:
    """The robots ``--robot`` takes by name, for the help and the refusal."""
    return (f"{', '.join(sorted(ERD_ARMS))} (example-robot-data), "
            f"{', '.join(PRESETS)} (dual-arm presets)")


def erd_robots() -> Path | None:
    """The robots folder of example-robot-data, or None (``spacerobot.urdf.example_robot_data``)."""
    from spacerobot.urdf import example_robot_data

    return example_robot_data()


def clamped_manoeuvre(joints) -> tuple[list[float], list[float], list[str]]:
    """(q_start, q_end, notes) of the example's default manoeuvre for the URDF ``joints``
    (``spacerobot.urdf.ArmJoint``): ``spacerobot.config.clamped_stroke`` per joint (from 0 by
    STROKE, both ends inside [lower, upper]); a note per joint clamped."""
    from spacerobot.config import STROKE, clamped_stroke

    start, end, notes = [], [], []
    for j in joints:
        lo, hi = float(j.lower), float(j.upper)
        q0, q1 = clamped_stroke(lo, hi)
        if (q0, q1) != (0.0, STROKE):
            notes.append(f"{j.name} {q0:.4g} -> {q1:.4g} {j.unit} (limits [{lo:.4g}, {hi:.4g}])")
        start.append(q0)
        end.append(q1)
    return start, end, notes


def _write_erd_file(path: Path, name: str, urdf: Path, tf: float,
                    manoeuvre: tuple[list[float], list[float]] | None) -> None:
    rel, ee, fixed = ERD_ARMS[name]
    fixed_list = ", ".join(f'"{j}"' for j in fixed)
    lines = [f"# {name} from example-robot-data on the paper's base (study.example)", "[base]",
             "mass = 100.0", "inertia = [30.0, 30.0, 30.0]", "mount = [0.0, 0.0, 0.5]", "",
             "[arm]", f'urdf = "{urdf}"', f'end_effector = "{ee}"',
             f"fixed_joints = [{fixed_list}]", "", "[task.trajectory]", f"tf = {tf!r}"]
    if manoeuvre is not None:
        q_start, q_end = ([0.0] * 6 + list(q) for q in manoeuvre)
        lines += [f"q_start = {[float(v) for v in q_start]!r}",
                  f"q_end = {[float(v) for v in q_end]!r}"]
    path.write_text("\n".join(lines) + "\n")


def erd_robot_file(folder: Path, name: str, tf: float = DEFAULT_TF) -> Path:
    """Write a robot file mounting example-robot-data's arm ``name`` on the paper's base, its
    manoeuvre inside the joint limits (``clamped_manoeuvre``); return its path."""
    return erd_robot(folder, name, tf)[0]


def erd_robot(folder: Path, name: str, tf: float = DEFAULT_TF) -> tuple[Path, list[str]]:
    """``erd_robot_file`` and the notes of the joints whose manoeuvre was clamped."""
    from spacerobot import robot

    robots = erd_robots()
    if robots is None:
        raise FileNotFoundError("example-robot-data is not installed: pip install "
                                "example-robot-data (or '.[test]')")
    path = folder / f"{name}.toml"
    urdf = robots / ERD_ARMS[name][0]
    _write_erd_file(path, name, urdf, tf, None)  # read once for the joints and their limits
    q_start, q_end, notes = clamped_manoeuvre(robot.load(path).arm.joints)
    _write_erd_file(path, name, urdf, tf, (q_start, q_end))
    return path, notes


def manoeuvre_outside_limits(desc) -> list[str]:
    """The joints of the URDF arms whose manoeuvre (the robot file's [task], or the default)
    starts or ends outside their limits, as notes (by coordinate name); none for DH arms (no
    limits)."""
    from spacerobot.config import TrajectoryConfig

    traj = TrajectoryConfig(robot=desc)
    names = [c.name for c in desc.coordinates()]
    notes, first = [], 6
    for arm in desc.chains():
        for k, j in enumerate(arm.urdf.joints if arm.urdf is not None else ()):
            i = first + k
            q0, q1 = float(traj.q_start[i]), float(traj.q_end[i])
            if not (j.lower <= q0 <= j.upper and j.lower <= q1 <= j.upper):
                notes.append(f"{names[i]} {q0:.4g} -> {q1:.4g} {j.unit} outside its limits "
                             f"[{j.lower:.4g}, {j.upper:.4g}]")
        first += arm.links
    return notes


def _figure(results: dict, coords, out: Path) -> Path:
    """The joints' tracking errors q_des - q of both runs, one panel per joint (the desired
    and actual angles lie on top of each other at this scale and say nothing)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .figures import _save

    joints = list(coords[6:])
    fig, axes = plt.subplots(len(joints), 1, figsize=(8, 0.4 + 1.6 * len(joints)), sharex=True,
                             squeeze=False)
    axes = axes[:, 0]
    for k, (ax, c) in enumerate(zip(axes, joints)):
        for case, r in results.items():
            ax.plot(r["time"], r[f"Trajectory.q_des.{c.name}"] - r[f"Plant.q.{c.name}"],
                    lw=1.2, label=case.upper())
        ax.set_title(f"({chr(ord('a') + k)}) {c.name}", fontsize=8, loc="left", pad=2)
        ax.set_ylabel(f"error [{c.unit}]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3, loc="upper right")
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle("joint tracking errors q_des - q", fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def run(robot_file: Path, out: Path, stop: float, notes: list[str] = ()) -> dict:
    """Build, run both laws, write ``out/report.md``, ``out/joints.png`` and the viewers
    ``out/motion-nominal.gif`` and ``out/viewer-nominal.html``; return the facts. ``notes``:
    sentences the report states about the manoeuvre (clamping)."""
    import cosim
    from fmus import build
    from spacerobot import robot, variants
    from spacerobot.config import TrajectoryConfig
    from campaigns.metrics import itae
    from viewer import Robot
    from viewer.report import write_motion

    desc = robot.load(robot_file)
    traj = TrajectoryConfig(robot=desc)
    notes = list(notes) + [f"Outside the joint limits: {n}." for n in
                           manoeuvre_outside_limits(desc)]
    if stop < traj.tf:
        notes.append(f"The run stops at t = {stop:g} s, before the manoeuvre ends at "
                     f"tf = {traj.tf:g} s: the errors and ITAE are those of a half-finished "
                     "motion.")
    for n in notes:
        print(f"note: {n}")
    fmus = out / "fmus"
    build.main(["--out", str(fmus), "--robot", str(robot_file)])
    coords = desc.coordinates()
    results, facts = {}, {}
    for case in variants.of_robot(desc)[:2]:
        tic = time.perf_counter()
        r = cosim.simulate(fmus / "SpaceRobot.ssp", variant=case, stop=stop)
        error = np.column_stack([r[f"Trajectory.q_des.{c.name}"] - r[f"Plant.q.{c.name}"]
                                 for c in coords])
        results[case] = r
        facts[case] = {"wall": time.perf_counter() - tic, "itae": itae(r["time"], error),
                       "final": np.abs(error[-1])}
    png = _figure(results, coords, out / "joints.png")
    lines = [f"# {robot_file.stem}: FSMC and SMC on the free-flying base", "",
             f"Robot file `{robot_file}`: {desc.n_joints} arm joints, {len(coords)} coordinates; "
             f"{stop:g} s at h = 1 ms through the master (`cosim`), FMUs in `{fmus}`. "
             f"Manoeuvre: quintic from t = {traj.t0:g} s to tf = {traj.tf:g} s, then hold.", ""]
    lines += [f"- {n}" for n in notes] + ([""] if notes else [])
    lines += ["| case | wall [s] | largest final error [m or rad] | ITAE, sum over coordinates "
              "[m s² + rad s²] |", "|---|---|---|---|"]
    for case, f in facts.items():
        lines.append(f"| {case} | {f['wall']:.2f} | {f['final'].max():.3g} | "
                     f"{f['itae'].sum():.4g} |")
    lines += ["", "ITAE = ∫ t |e(t)| dt per coordinate:", "",
              "| coordinate | " + " | ".join(facts) + " |", "|---|" + "---|" * len(facts)]
    for k, c in enumerate(coords):
        lines.append(f"| {c.name} [{c.unit} s²] | "
                     + " | ".join(f"{f['itae'][k]:.4g}" for f in facts.values()) + " |")
    lines += ["", f"![joint tracking errors]({png.name})", ""]
    if len(desc.chains()) > 1:
        from . import arms
        lines += arms.report_lines(desc, results, out)
    # a frame every 0.2 s of simulation: the manoeuvre lasts a few seconds
    lines += write_motion(out, results, {"nominal": tuple(results)}, gifs=("nominal",),
                          robot=Robot.from_description(desc), speed=2.0)
    (out / "report.md").write_text("\n".join(lines))
    return facts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m study.example", formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(__doc__.split("\n\n")[0].replace("\n", " "), 79),
        epilog="\n\n".join(__doc__.split("\n\n")[1:]))
    parser.add_argument("--robot", required=True, metavar="NAME_OR_FILE",
                        help=f"one of {known_robots()}, or the path of a robot file")
    parser.add_argument("--stop", type=float, default=6.0,
                        help="horizon [s] (default 6); before the end of the manoeuvre it is said")
    parser.add_argument("--tf", type=float,
                        help=f"end of the manoeuvre [s] for the example-robot-data arms (default "
                             f"{DEFAULT_TF:g}); a robot file's is its [task.trajectory] tf")
    parser.add_argument("--out", type=Path, help="output folder (default results/example-NAME)")
    args = parser.parse_args(argv)
    out = args.out or Path("results") / f"example-{Path(args.robot).stem}"
    try:
        if args.robot not in ERD_ARMS:
            if args.robot not in PRESETS and not Path(args.robot).is_file():
                raise FileNotFoundError(
                    f"--robot {args.robot}: neither a robot file nor a known robot "
                    f"({known_robots()})")
            if args.tf is not None:
                file = preset_file(args.robot) if args.robot in PRESETS else args.robot
                raise ValueError(f"--tf {args.tf:g}: applies to the example-robot-data arms "
                                 f"only; the manoeuvre of the robot file {file} ends at "
                                 "its [task.trajectory] tf (set it there)")
        if not args.stop > 0:
            raise ValueError(f"--stop {args.stop:g}: must be > 0 s")
        if args.tf is not None and not args.tf > 0:
            raise ValueError(f"--tf {args.tf:g}: must be > 0 s")
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        if args.robot in ERD_ARMS:
            robot_file, clamped = erd_robot(
                out, args.robot, DEFAULT_TF if args.tf is None else args.tf)
            notes = [f"Default manoeuvre clamped into the joint limits: {n}." for n in clamped]
        elif args.robot in PRESETS:
            robot_file, notes = preset_file(args.robot), []
        else:
            robot_file, notes = Path(args.robot), []
        facts = run(robot_file, out, args.stop, notes)
    except (FileNotFoundError, ValueError) as exc:
        if created:  # a refused run leaves no folder behind
            shutil.rmtree(out, ignore_errors=True)
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for case, f in facts.items():
        print(f"{case}: ITAE sum {f['itae'].sum():.4g}, wall {f['wall']:.2f} s")
    print(f"report -> {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
