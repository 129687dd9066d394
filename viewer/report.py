"""The viewers for a study: GIFs and interactive pages of run pairs, and the report's section.

A study calls ``write_motion`` once with its loaded runs; it writes, into the study's folder,
``motion-<pair>.gif`` for the pairs named in ``gifs`` and ``viewer-<pair>.html`` for every pair,
and returns the markdown lines that embed them (file sizes, frame rate and render times
included). The GIFs are drawn in forked worker processes while the pages are built; a caller
with its own process pool (the study draws its figures in the same one) uses ``Motion``.
"""
from __future__ import annotations

import contextlib
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Mapping, Sequence

from .animation import AnimationInfo, animate
from .page import visualizer, write_html
from .runs import Robot, Run, run_from_columns


def _gif_job(runs: list[Run], robot: Robot, path: Path, fps: float, speed: float):
    return animate(runs, robot, path, fps=fps, speed=speed)


def _mb(n: int) -> str:
    return f"{n / 1e6:.2f} MB"


def _triangles(info) -> str:
    """", 11 meshes, 19718 triangles per run" (a GIF's or page's info), "" without meshes."""
    return f", {info.meshes} meshes, {info.triangles} triangles per run" if info.meshes else ""


class Motion:
    """The viewers of run pairs in two halves, so that a caller's pool can draw the GIFs among
    its other jobs: ``submit(pool)`` hands the GIFs to a forked process pool (None: drawn
    here, now), ``finish()`` builds the pages in this process meanwhile, waits for the GIFs
    and returns the report section. Arguments as ``write_motion``."""

    def __init__(self, out: Path | str, runs: Mapping[str, Mapping],
                 pairs: Mapping[str, Sequence[str]], gifs: Sequence[str] = (),
                 robot: Robot | None = None, fps: float = 10.0, speed: float = 5.0,
                 level: int = 2):
        self.out, self.pairs, self.level = Path(out), pairs, level
        self.robot = robot or Robot.from_description()
        unknown = sorted({g for g in gifs if g not in pairs})
        if unknown:
            raise ValueError(f"gifs {unknown}: not among the pairs {sorted(pairs)}")
        self.selected = {p: [run_from_columns(runs[n], n, n) for n in names]
                         for p, names in pairs.items()}
        self.gif_args = {p: (self.selected[p], self.robot, self.out / f"motion-{p}.gif", fps,
                             speed) for p in gifs}
        self.gifs: dict = {}

    def submit(self, pool=None) -> None:
        """Start the GIFs on ``pool`` (an Executor), or draw them now if None."""
        for p, a in self.gif_args.items():
            self.gifs[p] = _gif_job(*a) if pool is None else pool.submit(_gif_job, *a)

    def finish(self) -> list[str]:
        """Build the pages, wait for the GIFs, return the report section (markdown lines)."""
        vis = visualizer()
        page_info = {p: write_html(r, self.robot, self.out / f"viewer-{p}.html", vis=vis)
                     for p, r in self.selected.items()}
        gif_info = {p: g if isinstance(g, AnimationInfo) else g.result()
                    for p, g in self.gifs.items()}
        return _section(self.robot, self.pairs, gif_info, page_info, self.level)


def write_motion(out: Path | str, runs: Mapping[str, Mapping], pairs: Mapping[str, Sequence[str]],
                 gifs: Sequence[str] = (), robot: Robot | None = None, jobs: int = 1,
                 fps: float = 10.0, speed: float = 5.0, level: int = 2) -> list[str]:
    """Write the viewers of run pairs into ``out`` and return the report section (markdown).

    Parameters
    ----------
    out : path
        Folder for ``motion-<pair>.gif`` and ``viewer-<pair>.html``.
    runs : mapping
        ``{run name: {column: array}}`` as ``cosim.recorder.read_csv`` returns.
    pairs : mapping
        ``{pair name: (run name, run name, ...)}``: the runs shown side by side, left to right.
    gifs : sequence of str
        Pair names that also get an animated GIF.
    robot : Robot, optional
        Default ``Robot.from_description()`` (the paper's robot).
    jobs : int
        Worker processes for the GIFs (forked; 1 draws them in this process).
    fps, speed : float
        GIF frame rate and simulated seconds per GIF second (see ``viewer.animate``).
    level : int
        Heading level of the section.
    """
    motion = Motion(out, runs, pairs, gifs, robot, fps, speed, level)
    with forked_pool(min(jobs, len(motion.gif_args))) as pool:
        motion.submit(pool)
        return motion.finish()  # the pages are built here meanwhile


@contextlib.contextmanager
def forked_pool(workers: int):
    """A process pool of ``workers`` forked workers (they inherit what this process has
    loaded), or None, meaning "do the work here", for fewer than 2 or where fork is missing."""
    if workers <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        yield None
        return
    with ProcessPoolExecutor(max_workers=workers,
                             mp_context=multiprocessing.get_context("fork")) as pool:
        yield pool


def _section(robot: Robot, pairs, gif_info: dict, page_info: dict, level: int) -> list[str]:
    """The report section of the GIFs and pages written."""
    h = "#" * level
    meshes = robot.skeleton.meshes
    links = (f"the links as the robot's {len(meshes)} visual meshes from its URDF, decimated,"
             if meshes else "the links as sticks between the joint frames,")
    lines = [f"{h} Motion: animations and interactive 3D viewers", "",
             f"Drawn from the recorded configurations by `viewer` (docs/viewer.md): the base as "
             f"a box in its attitude, {links} placed by the forward kinematics of the robot's "
             "pinocchio model, the end-effector path desired (dashed: forward kinematics of "
             "`Trajectory.q_des`) and actual, and the end-effector error.", ""]
    for p, info in gif_info.items():
        names = pairs[p]
        lines += [f"![{' vs '.join(names)}]({info.path.name})", "",
                  f"*{p}: {', '.join(names)} (left to right). {info.frames} frames at "
                  f"{info.fps:g} frames/s, {info.speed:g}x real time (one frame every "
                  f"{info.speed / info.fps:g} s of simulation), {info.duration:.1f} s long; "
                  f"{_mb(info.bytes)}, drawn in {info.render_seconds:.1f} s "
                  f"({info.cpu_seconds:.1f} s of CPU){_triangles(info)}.*", ""]
    lines += ["Interactive viewers: one self-contained HTML page per pair (meshcat; opens "
              "offline in any browser with WebGL): play, pause, a time slider and the playback "
              "rate in the panel at the top right, drag to orbit, wheel to zoom; "
              "`#t=SECONDS` at the end of the address opens it paused at that time.", ""]
    lines += [f"- [{p}]({info.path.name}): {', '.join(pairs[p])}; {info.keyframes} keyframes "
              f"per run, {_mb(info.bytes)}, built in {info.build_seconds:.1f} s"
              f"{_triangles(info)}" for p, info in page_info.items()]
    return lines + [""]

