"""Animated GIF of recorded runs, side by side (matplotlib's Agg canvas, blitted, and Pillow).

Each run gets a 3D panel: the base as a box in its attitude, the links as the robot's visual
meshes where it has them (``viewer.meshes``, decimated to at most ``MESH_TRIANGLES`` triangles
per panel, drawn as one ``Poly3DCollection`` shaded by a fixed light) and as sticks between
the joint frames otherwise, the joints as dots, the desired end-effector path (forward
kinematics of the recorded reference, dashed) and the actual one traced up to the current
time, the current
end-effector error, and one clock for all panels. The panels share their axis limits, so the
same motion looks the same in each.

Frames are sampled at ``speed / fps`` seconds of simulated time: with the defaults (10 frames
per second, 5x real time) a 30 s run is 61 frames, a 6 s GIF.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from .meshes import within_budget
from .runs import Robot, Run, sample_times
from .skeleton import BOX_FACES

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
PATH_SAMPLES = 600  # end-effector path: at most this many points per run
#: Triangles of the robot's meshes per panel: matplotlib sorts and fills each one per frame
MESH_TRIANGLES = 3000
_LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])  # world frame


def _shade(triangles: np.ndarray, rgb) -> np.ndarray:
    """RGBA of each triangle (..., 3, 3) lit by _LIGHT: 35 % ambient, 65 % diffuse (two-sided)."""
    n = np.cross(triangles[..., 1, :] - triangles[..., 0, :],
                 triangles[..., 2, :] - triangles[..., 0, :])
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    light = 0.35 + 0.65 * np.abs(n @ _LIGHT)
    out = np.ones(light.shape + (4,))
    out[..., :3] = light[..., None] * np.asarray(rgb)[:3]
    return out


@dataclass(frozen=True)
class AnimationInfo:
    """What ``animate`` wrote: the file, its frame count and rate, sizes and timings."""

    path: Path
    frames: int
    fps: float
    speed: float        # simulated seconds per second of GIF
    duration: float     # s of GIF
    bytes: int
    render_seconds: float  # wall time
    cpu_seconds: float     # CPU time of this process (independent of the machine's load)
    meshes: int = 0        # mesh objects per panel (the robot's visual meshes drawn)
    triangles: int = 0     # their triangles per panel, after decimation


def frame_times(runs: list[Run], fps: float, speed: float) -> np.ndarray:
    """Simulated times (s) of the frames: from the earliest start to the latest end, every
    ``speed / fps`` s, the last frame at the end."""
    if not fps > 0 or not speed > 0:
        raise ValueError(f"fps = {fps!r}, speed = {speed!r}: both must be > 0")
    return sample_times(runs, speed / fps)


class _Track:
    """Everything one panel shows, precomputed at the frame times (world frame, m)."""

    def __init__(self, robot: Robot, run: Run, times: np.ndarray, meshes=()):
        sk = robot.skeleton
        robot.check(run)
        idx = run.indices(times)
        q = robot.model_q(run.q[idx])
        self.sticks = np.array([sk.stick_points(qk)[sk.bare] for qk in q])  # (F, S, 2, 3)
        self.triangles = np.array([_world_triangles(meshes, sk.mesh_poses(qk)) for qk in q])
        self.corners = np.array([sk.base_corners(qk) for qk in q])     # (F, 8, 3)
        self.ee = sk.end_effector_path(q)                               # (F, 3)
        self.path_time, self.path, self.path_des = robot.end_effector_paths(run, PATH_SAMPLES)
        self.ee_des = (sk.end_effector_path(robot.model_q(run.q_des[idx]))
                       if run.q_des is not None else None)
        self.times = times

    def points(self) -> np.ndarray:
        parts = [self.sticks.reshape(-1, 3), self.corners.reshape(-1, 3), self.path,
                 self.triangles.reshape(-1, 3)]
        if self.path_des is not None:
            parts.append(self.path_des)
        return np.vstack(parts)


def _world_triangles(meshes, poses) -> np.ndarray:
    """Corners (n, 3, 3) of every triangle of ``meshes`` at their world ``poses``
    (``Skeleton.mesh_poses``: ``meshes`` are the skeleton's, decimated, in its order)."""
    parts = [np.zeros((0, 3, 3))]
    for m, pose in zip(meshes, poses):
        parts.append((m.vertices @ pose.rotation.T + pose.translation)[m.faces])
    return np.concatenate(parts)


def write_gif(frames: list[np.ndarray], out: Path, fps: float) -> Path:
    """Write RGBA ``frames`` (each (h, w, 4) uint8, C-contiguous, as Agg's ``buffer_rgba``; the
    alpha is ignored) as a looping GIF at ``fps`` frames per second, atomically (temporary file
    + rename).

    One 256-colour palette for the whole GIF (median cut over four frames spread over it) and
    no dithering; each colour the frames use is mapped to its nearest palette entry once, so a
    frame costs one table lookup per pixel (Pillow's own per-frame quantisation cost 35 ms a
    frame, and its mapping onto a given palette is approximate: white came out as 250)."""
    from PIL import Image
    # each pixel as one 24-bit number R + G << 8 + B << 16 (little-endian bytes R, G, B, A),
    # one frame at a time into one buffer (a packed copy of every frame was 16 000 page faults)
    packed = np.empty(frames[0].shape[:2], dtype=np.uint32)

    def pack(frame: np.ndarray) -> np.ndarray:
        return np.bitwise_and(frame.view("<u4")[..., 0], 0xFFFFFF, out=packed)
    used = np.zeros(1 << 24, dtype=bool)
    first = pack(frames[0]).copy()
    used[first] = True
    for f in frames[1:]:  # most of a frame is the still background of the first: skip it
        p = pack(f)
        used[p[p != first]] = True
    colours = np.flatnonzero(used)
    rgb = np.column_stack((colours & 255, (colours >> 8) & 255, colours >> 16)).astype(float)
    picks = np.unique(np.linspace(0, len(frames) - 1, 4).round().astype(int))
    strip = Image.fromarray(np.concatenate([frames[i][..., :3] for i in picks], axis=0))
    palette = np.array(strip.quantize(colors=256, method=Image.Quantize.MEDIANCUT)
                       .getpalette()[:768], dtype=float).reshape(-1, 3)
    # nearest entry: argmin over the palette of |c - p|^2 - |c|^2 = |p|^2 - 2 c.p, a matrix
    # product; every term is a whole number below 2^53, so exact, and ties go to the first
    # entry as with the distances themselves. In slices of 1024 colours: a (colours x 256)
    # temporary of its own would cost more in page faults than the arithmetic.
    norms, nearest = (palette ** 2).sum(axis=1), np.empty(len(colours), dtype=np.uint8)
    for i in range(0, len(colours), 1024):
        nearest[i:i + 1024] = (norms - 2.0 * rgb[i:i + 1024] @ palette.T).argmin(axis=1)
    lookup = np.zeros(1 << 24, dtype=np.uint8)
    lookup[colours] = nearest
    flat = palette.astype(np.uint8).ravel().tolist()
    images = []
    for f in frames:
        image = Image.fromarray(lookup[pack(f)], mode="P")
        image.putpalette(flat)
        images.append(image)
    tmp = out.with_name(f".{out.stem}.tmp{out.suffix}")
    try:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(1000 / fps), loop=0)
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def _limits(tracks: list[_Track]) -> tuple[np.ndarray, float]:
    pts = np.vstack([t.points() for t in tracks])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return (lo + hi) / 2, 0.55 * float(np.max(hi - lo))


def _round_length(x: float) -> float:
    """The largest 1, 2 or 5 times a power of ten not above ``x`` (> 0), for a scale bar."""
    p = 10.0 ** np.floor(np.log10(x))
    return float(max(m * p for m in (1, 2, 5) if m * p <= x * (1 + 1e-12)))


def animate(runs: list[Run], robot: Robot, out: Path | str, fps: float = 10.0,
            speed: float = 5.0, dpi: int = 80, panel_size: float = 4.6,
            title: str | None = None) -> AnimationInfo:
    """Write an animated GIF of ``runs`` side by side (one 3D panel each) to ``out``.

    Parameters
    ----------
    runs : list of Run
        One to four runs of the same robot; each must have ``robot``'s nq coordinates.
    robot : Robot
        The robot and its coordinate order.
    out : path
        The ``.gif`` to write (its folder is created).
    fps : float
        Frames per second of the GIF.
    speed : float
        Simulated seconds per second of GIF (frames every ``speed / fps`` s of simulation).
    dpi, panel_size : int, float
        Resolution and size of one panel (inches); the GIF is
        ``len(runs) * panel_size * dpi`` by ``panel_size * dpi`` pixels.
    title : str, optional
        Line above the panels (default: the run labels joined by " vs ").

    Returns
    -------
    AnimationInfo
    """
    if not 1 <= len(runs) <= len(COLORS):
        raise ValueError(f"animate: {len(runs)} runs given, 1 to {len(COLORS)} supported")
    tic, cpu = _time.perf_counter(), _time.process_time()
    out = Path(out)
    times = frame_times(runs, fps, speed)
    meshes, _ = within_budget(robot.skeleton.meshes, MESH_TRIANGLES, robot.skeleton.length)
    tracks = [_Track(robot, run, times, meshes) for run in runs]
    centre, half = _limits(tracks)
    fig = Figure(figsize=(panel_size * len(runs), panel_size), dpi=dpi)  # no pyplot state
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.88, wspace=0)
    clock = fig.text(0.5, 0.955, "", ha="center", va="center", fontsize=12, family="monospace")
    fig.text(0.5, 0.905, title or " vs ".join(r.label for r in runs), ha="center",
             va="center", fontsize=10)
    artists = []
    for k, (run, track) in enumerate(zip(runs, tracks)):
        color = COLORS[k]
        ax = fig.add_subplot(1, len(runs), k + 1, projection="3d")
        ax.set_box_aspect((1, 1, 1), zoom=1.4)
        for axis, c in zip("xyz", centre):
            getattr(ax, f"set_{axis}lim")(c - half, c + half)
        # no axis boxes, ticks and labels: they cost two thirds of the drawing time; a triad
        # of the inertial axes in a corner of the view gives direction and scale instead
        ax.set_axis_off()
        ax.view_init(elev=22, azim=-58)
        corner, arm = centre - 0.9 * half, _round_length(0.3 * half)
        for e in np.eye(3):
            ax.plot(*np.array([corner, corner + arm * e]).T, color="0.45", lw=1.0)
        ax.text(*(corner - 0.25 * arm * np.array([0, 0, 1])), f"x y z, {arm:g} m",
                color="0.35", fontsize=7, ha="left", va="top")
        if track.path_des is not None:
            ax.plot(*track.path_des.T, color="0.35", ls="--", lw=1.0)
        trail, = ax.plot([], [], [], color=color, lw=1.6)
        box = Poly3DCollection([], facecolor=color, edgecolor="0.2", alpha=0.25, lw=0.6)
        ax.add_collection3d(box)
        links = Poly3DCollection([], lw=0, antialiased=False)
        ax.add_collection3d(links)
        rgb = to_rgba(color)
        sticks = [ax.plot([], [], [], color=color, lw=3.5, solid_capstyle="round")[0]
                  for _ in range(track.sticks.shape[1])]
        joints, = ax.plot([], [], [], "o", color="0.15", ms=3.5)
        tip, = ax.plot([], [], [], "o", color="k", ms=4.5, mfc=color)
        ax.text2D(0.5, 0.97, run.label, transform=ax.transAxes, ha="center", va="top",
                  fontsize=11, color=color, weight="bold")
        err = ax.text2D(0.5, 0.90, "", transform=ax.transAxes, ha="center", va="top",
                        fontsize=8, family="monospace")
        artists.append((track, trail, box, links, rgb, sticks, joints, tip, err))

    # one legend for all panels (texts are the most expensive part of a frame)
    handles = [Line2D([], [], color="0.35", ls="--", lw=1.0, label="desired EE path"),
               Line2D([], [], color="0.3", lw=1.6, label="actual EE path (run colour)")]
    fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=8, frameon=False)

    def update(f: int):
        t = times[f]
        clock.set_text(f"t = {t:5.1f} s")
        for track, trail, box, links, rgb, sticks, joints, tip, err in artists:
            box.set_verts([track.corners[f][list(face)] for face in BOX_FACES])
            links.set_verts(track.triangles[f])
            links.set_facecolor(_shade(track.triangles[f], rgb))
            for line, (a, b) in zip(sticks, track.sticks[f]):
                line.set_data_3d(*np.array([a, b]).T)
            joints.set_data_3d(*track.sticks[f][:, 0].T)  # stick starts = joint origins
            tip.set_data_3d(*track.ee[f][:, None])
            upto = track.path_time <= t + 1e-9
            trail.set_data_3d(*track.path[upto].T)
            if track.ee_des is not None:
                error = 1e3 * np.linalg.norm(track.ee[f] - track.ee_des[f])
                err.set_text(f"EE error {error:6.1f} mm")

    # Blitting: everything that does not move (titles, legend, triads, desired paths) is drawn
    # once, the moving artists are drawn over a copy of it per frame; a full redraw of a frame
    # spent most of its time laying out and rasterising the same texts again.
    canvas = fig.canvas
    canvas.draw()  # the moving artists are empty yet: this is the background
    background = canvas.copy_from_bbox(fig.bbox)
    frames = []
    for f in range(len(times)):
        update(f)
        canvas.restore_region(background)
        for track, trail, box, links, rgb, sticks, joints, tip, err in artists:
            ax = trail.axes
            for artist in (trail, box, links, *sticks, joints, tip, err):
                if isinstance(artist, Poly3DCollection):
                    artist.do_3d_projection()  # depth-sorts its faces in the fixed view
                ax.draw_artist(artist)
        fig.draw_artist(clock)
        frames.append(np.array(canvas.buffer_rgba()))
    out.parent.mkdir(parents=True, exist_ok=True)
    write_gif(frames, out, fps)
    return AnimationInfo(out, len(times), fps, speed, len(times) / fps, out.stat().st_size,
                         _time.perf_counter() - tic, _time.process_time() - cpu,
                         sum(1 for m in meshes if len(m.faces)),
                         sum(len(m.faces) for m in meshes))
