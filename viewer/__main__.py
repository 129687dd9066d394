"""Command line of the viewers.

    python -m viewer animate RUN.csv [RUN2.csv ...] [--robot ROBOT.toml] --out motion.gif
                             [--fps 10] [--speed 5]
    python -m viewer html    RUN.csv [RUN2.csv ...] [--robot ROBOT.toml] --out viewer.html
                             [--key-rate 10] [--spacing M]
    python -m viewer check   PAGE.html [--at 0 10] [--screenshots DIR]

RUN.csv: as written by ``python -m cosim run`` (``Plant.q.*`` columns, and
``Trajectory.q_des.*`` for the desired path). Runs are shown side by side in the order given,
labelled by their file names. ``--robot``: a robot description TOML (default: the paper's).
``check`` opens a page in headless Chromium, prints its problems (console errors, uncaught
exceptions, requests leaving the machine) and writes screenshots at the given times.
Exit status: 0 done, 1 ``check`` found problems, 2 bad arguments or input (one line on stderr).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _robot(path: Path | None):
    from spacerobot import robot as robot_mod

    from .runs import Robot
    if path is not None and not path.is_file():
        raise ValueError(f"--robot {path}: no such file")
    return Robot.from_description(robot_mod.load(path) if path else None)


def _check(page: Path, times: list[float], shots: Path | None) -> int:
    from .browser import Browser
    if not page.is_file():
        raise ValueError(f"{page}: no such file")
    with Browser() as browser:
        for t in times:
            browser.open(f"{page.resolve().as_uri()}#t={t:g}",
                         "window.viewerStatus && window.viewerStatus.ready")
            if shots is not None:
                shots.mkdir(parents=True, exist_ok=True)
                shot = shots / f"{page.stem}-t{t:g}.png"
                browser.screenshot(shot)
                print(f"screenshot t = {t:g} s -> {shot}")
        problems = list(browser.problems)
    for p in problems:
        print(f"problem: {p}")
    print(f"{page}: {len(problems)} problems")
    return 1 if problems else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m viewer", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, helptext in (("animate", "animated GIF of runs side by side"),
                           ("html", "interactive 3D page of runs side by side")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("runs", type=Path, nargs="+", help="recorded CSV files")
        p.add_argument("--robot", type=Path, help="robot description TOML (default: the paper's)")
        p.add_argument("--out", type=Path, required=True, help="file to write")
    sub.choices["animate"].add_argument("--fps", type=float, default=10.0,
                                        help="frames per second (default 10)")
    sub.choices["animate"].add_argument("--speed", type=float, default=5.0,
                                        help="simulated seconds per GIF second (default 5)")
    sub.choices["html"].add_argument("--key-rate", type=float, default=10.0,
                                     help="keyframes per simulated second (default 10)")
    sub.choices["html"].add_argument("--spacing", type=float,
                                     help="distance between runs [m] (default: no overlap; 0 "
                                          "overlays them)")
    check = sub.add_parser("check", help="open a page in headless Chromium: problems, screenshots")
    check.add_argument("page", type=Path)
    check.add_argument("--at", type=float, nargs="+", default=[0.0], metavar="T",
                       help="simulated times to open the page at [s] (default 0)")
    check.add_argument("--screenshots", type=Path, help="folder for PNG screenshots")
    args = parser.parse_args(argv)

    from spacerobot.robot import ParameterError

    from .runs import load_run
    try:
        if args.command == "check":
            return _check(args.page, args.at, args.screenshots)
        robot = _robot(args.robot)
        runs = [load_run(p) for p in args.runs]
        if args.command == "animate":
            from .animation import animate
            info = animate(runs, robot, args.out, fps=args.fps, speed=args.speed)
            print(f"{info.path}: {info.frames} frames at {info.fps:g} fps ({info.speed:g}x real "
                  f"time), {info.bytes / 1e6:.2f} MB, {info.render_seconds:.1f} s "
                  f"({info.cpu_seconds:.1f} s CPU)")
        else:
            from .page import write_html
            info = write_html(runs, robot, args.out, key_rate=args.key_rate,
                              spacing=args.spacing)
            print(f"{info.path}: {info.keyframes} keyframes per run, {info.bytes / 1e6:.2f} MB, "
                  f"{info.build_seconds:.1f} s")
    except (ValueError, ParameterError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
