"""Bring your own robot: build the FMUs for an arm on the paper's free-flying base, run FSMC and
SMC through the master, and write a short report with figures, an animated GIF of both runs and
an interactive 3D page (``viewer``; the URDF's visual meshes where the arm has them).

    python -m study.example --robot panda [--stop 6] [--out results/example-panda]
    python -m study.example --robot ur5
    python -m study.example --robot dual-paper --stop 12   # two arms: the paper's future work
    python -m study.example --robot my_robot.toml

``panda`` and ``ur5`` are arms of the PyPI package example-robot-data, mounted on the paper's
base (Panda's two fingers locked at 0); ``dual-paper`` and ``dual-ur5`` the dual-arm presets of
spacerobot/data/ (two paper arms, two UR5 arms), whose report adds a section per arm
(``study.arms``); a path is any robot file (docs/architecture.md,
README "Bring your own robot"). The manoeuvre is the robot file's [task] (default: base held
at the origin, every joint from 0 to 0.5 rad in ``--tf`` seconds).
"""
from __future__ import annotations

import argparse
import sys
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


def preset_file(name: str) -> Path:
    """The robot file of preset ``name`` (PRESETS)."""
    from spacerobot import robot

    return Path(robot.__file__).resolve().parent / "data" / PRESETS[name]


def erd_robots() -> Path | None:
    """The robots folder of example-robot-data (a cmeel package beside pinocchio), or None."""
    import pinocchio

    for parent in Path(pinocchio.__file__).resolve().parents:
        candidate = parent / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    return None


def erd_robot_file(folder: Path, name: str, tf: float = 2.0) -> Path:
    """Write a robot file mounting example-robot-data's arm ``name`` on the paper's base."""
    robots = erd_robots()
    if robots is None:
        raise FileNotFoundError("example-robot-data is not installed: pip install "
                                "example-robot-data (or '.[test]')")
    rel, ee, fixed = ERD_ARMS[name]
    path = folder / f"{name}.toml"
    fixed_list = ", ".join(f'"{j}"' for j in fixed)
    path.write_text(f"""# {name} from example-robot-data on the paper's base (study.example)
[base]
mass = 100.0
inertia = [30.0, 30.0, 30.0]
mount = [0.0, 0.0, 0.5]

[arm]
urdf = "{robots / rel}"
end_effector = "{ee}"
fixed_joints = [{fixed_list}]

[task.trajectory]
tf = {tf!r}
""")
    return path


def _figure(results: dict, coords, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    joints = [c for c in coords[6:]]
    fig, axes = plt.subplots(len(joints), 1, figsize=(8, 1.6 * len(joints)), sharex=True)
    for ax, c in zip(np.atleast_1d(axes), joints):
        first = next(iter(results.values()))
        ax.plot(first["time"], first[f"Trajectory.q_des.{c.name}"], "k--", lw=1, label="desired")
        for case, r in results.items():
            ax.plot(r["time"], r[f"Plant.q.{c.name}"], lw=1.2, label=case.upper())
        ax.set_ylabel(f"{c.name}\n[{c.unit}]", fontsize=8)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8, ncol=3)
    np.atleast_1d(axes)[-1].set_xlabel("time t [s]")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def run(robot_file: Path, out: Path, stop: float) -> dict:
    """Build, run both laws, write ``out/report.md``, ``out/joints.png`` and the viewers
    ``out/motion-nominal.gif`` and ``out/viewer-nominal.html``; return the facts."""
    import cosim
    from fmus import build
    from spacerobot import robot, variants
    from campaigns.metrics import itae
    from viewer import Robot
    from viewer.report import write_motion

    desc = robot.load(robot_file)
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
             f"{stop:g} s at h = 1 ms through the master (`cosim`), FMUs in `{fmus}`.", "",
             "| case | wall [s] | largest final error | ITAE (sum over coordinates) |",
             "|---|---|---|---|"]
    for case, f in facts.items():
        lines.append(f"| {case} | {f['wall']:.2f} | {f['final'].max():.3g} | "
                     f"{f['itae'].sum():.4g} |")
    lines += ["", "ITAE per coordinate:", "",
              "| coordinate | " + " | ".join(facts) + " |", "|---|" + "---|" * len(facts)]
    for k, c in enumerate(coords):
        lines.append(f"| {c.name} [{c.unit}] | "
                     + " | ".join(f"{f['itae'][k]:.4g}" for f in facts.values()) + " |")
    lines += ["", f"![joint tracking]({png.name})", ""]
    if len(desc.chains()) > 1:
        from . import arms
        lines += arms.report_lines(desc, results, out)
    # a frame every 0.2 s of simulation: the manoeuvre lasts a few seconds
    lines += write_motion(out, results, {"nominal": tuple(results)}, gifs=("nominal",),
                          robot=Robot.from_description(desc), speed=2.0)
    (out / "report.md").write_text("\n".join(lines))
    return facts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study.example",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--robot", required=True,
                        help=f"one of {', '.join(ERD_ARMS)} (example-robot-data), "
                             f"{', '.join(PRESETS)} (dual-arm presets) or a robot file")
    parser.add_argument("--stop", type=float, default=6.0, help="horizon [s] (default 6)")
    parser.add_argument("--tf", type=float, default=3.0,
                        help="end of the manoeuvre for the example-robot-data arms [s]")
    parser.add_argument("--out", type=Path, help="output folder (default results/example-NAME)")
    args = parser.parse_args(argv)
    out = args.out or Path("results") / f"example-{Path(args.robot).stem}"
    out.mkdir(parents=True, exist_ok=True)
    try:
        robot_file = (erd_robot_file(out, args.robot, args.tf) if args.robot in ERD_ARMS
                      else preset_file(args.robot) if args.robot in PRESETS
                      else Path(args.robot))
        if not robot_file.is_file():
            raise FileNotFoundError(f"--robot {args.robot}: no such robot file")
        facts = run(robot_file, out, args.stop)
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for case, f in facts.items():
        print(f"{case}: ITAE sum {f['itae'].sum():.4g}, wall {f['wall']:.2f} s")
    print(f"report -> {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
