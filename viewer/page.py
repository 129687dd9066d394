"""Interactive 3D page of recorded runs: one self-contained HTML file, opened offline.

Built with the field's own tool, meshcat (PyPI ``meshcat``): the scene and a keyframe
animation go to a ``meshcat.Visualizer``, whose ``static_html()`` returns one page with
meshcat's viewer (three.js, its orbit controls, a dat.GUI panel) inlined, no network needed.
meshcat's panel (top right, "Animations > default") has play, pause, reset, a time slider
(simulated seconds) and the playback rate (timeScale); drag to orbit, wheel to zoom, right-drag
to pan. On top of meshcat's page we add a legend, a clock, and a URL fragment ``#t=SECONDS``
that opens the page paused at that time (what the browser test uses).

The runs stand side by side along the inertial x axis (``spacing``; 0 overlays them). Per
run: its inertial axes (0.5 m; red x, green y, blue z), the base box, the links as the robot's
visual meshes where it has them (``viewer.meshes``; decimated to at most ``MESH_TRIANGLES``
triangles, each a meshcat ``TriangularMeshGeometry`` in the run's colour) and as capsules
otherwise (a cylinder per stick, a sphere per joint), the end effector as a ball, the desired
end-effector path (grey) and the actual one (the run's colour). The animation has one
keyframe every ``1 / key_rate`` s of simulated time; three.js interpolates between them
(linearly for positions, spherically for attitudes).

No server runs: see ``InProcessWindow``.
"""
from __future__ import annotations

import html
import json
import re
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.recorder import atomic_write_text

from .runs import Robot, Run, sample_times

COLORS = (0x1F77B4, 0xFF7F0E, 0x2CA02C, 0xD62728)  # matplotlib's tab:blue, orange, green, red
_READY_SCRIPT = Path(__file__).with_name("page.js")
PATH_SAMPLES = 1500  # end-effector path lines: at most this many points per run
#: Triangles of the robot's meshes in a page, per run (the Panda's visual meshes have 134 913)
MESH_TRIANGLES = 30_000


@dataclass(frozen=True)
class PageInfo:
    """What ``write_html`` wrote: the file, its size, keyframes per run and build time."""

    path: Path
    bytes: int
    keyframes: int
    build_seconds: float
    meshes: int = 0     # mesh objects per run (the robot's visual meshes drawn)
    triangles: int = 0  # their triangles per run, after decimation


class _Replies:
    """Stands for the bridge's ZeroMQ socket: keeps what the bridge answers."""

    def send(self, data: bytes) -> None:
        self.last = data


class InProcessWindow:
    """meshcat's ViewerWindow without meshcat's server: no subprocess, no port.

    ``meshcat.Visualizer()`` starts meshcat's server (``meshcat.servers.zmqserver``) as a
    subprocess, whose HTTP file server listens on every interface (0.0.0.0:7000, seen with
    ``ss -ltn``), only to keep the scene and write the static page. This window hands each
    command straight to that server's own code -- its scene tree and its ``get_scene`` page
    writer, ``ZMQWebSocketBridge.handle_zmq`` -- on a bridge object created without its
    sockets. Same page, bit for bit, as through the server (meshcat 0.3.x).
    """

    def __init__(self):
        import umsgpack
        from meshcat.servers.tree import SceneTree
        from meshcat.servers.zmqserver import ZMQWebSocketBridge
        bridge = ZMQWebSocketBridge.__new__(ZMQWebSocketBridge)  # no __init__: no sockets
        bridge.tree, bridge.websocket_pool, bridge.zmq_socket = SceneTree(), set(), _Replies()
        self._bridge, self._pack = bridge, umsgpack.packb

    def send(self, command) -> None:
        """What ViewerWindow.send sends over ZeroMQ: type, path, msgpack of the command."""
        data = command.lower()
        self._bridge.handle_zmq([data["type"].encode("utf-8"), data["path"].encode("utf-8"),
                                 self._pack(data)])
        reply = self._bridge.zmq_socket.last
        if reply != b"ok":
            raise RuntimeError(f"meshcat refused {data['type']} {data['path']}: {reply!r}")

    def get_scene(self) -> str:
        """The static page of the scene so far (meshcat's viewer and the commands inlined)."""
        self._bridge.handle_zmq([b"get_scene"])
        return self._bridge.zmq_socket.last.decode("utf-8")


def visualizer():
    """A ``meshcat.Visualizer`` on an ``InProcessWindow``."""
    import meshcat
    return meshcat.Visualizer(window=InProcessWindow())


def key_times(runs: list[Run], key_rate: float) -> np.ndarray:
    """Keyframe times (s): every ``1 / key_rate`` s from the first start to the last end."""
    if not key_rate > 0:
        raise ValueError(f"key_rate = {key_rate!r}: must be > 0 (keyframes per simulated s)")
    return sample_times(runs, 1.0 / key_rate)


def _name(label: str) -> str:
    """A meshcat path element for a label (no slashes)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label) or "run"


def _hex(color: int) -> str:
    return f"#{color:06x}"


def _stick_transform(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """4x4 placing meshcat's unit cylinder (axis y, centred) from a to b."""
    d = b - a
    y = d / np.linalg.norm(d)
    helper = np.eye(3)[np.argmin(np.abs(y))]
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    t = np.eye(4)
    t[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    t[:3, 3] = (a + b) / 2
    return t


def _homogeneous(se3) -> np.ndarray:
    return np.asarray(se3.homogeneous, dtype=float)


def build_scene(vis, runs: list[Run], robot: Robot, spacing: float | None = None,
                key_rate: float = 10.0) -> tuple[int, tuple]:
    """Send ``runs`` as meshcat objects and one animation to ``vis``; return the keyframes
    per run and the meshes drawn for each run (decimated ``LinkMesh``).

    ``spacing`` (m): distance between neighbouring runs along x (default: the extent of the
    motion along x plus a quarter of the robot's size, so they do not overlap; 0 overlays
    them)."""
    from meshcat.animation import Animation

    from .meshes import within_budget

    if not 1 <= len(runs) <= len(COLORS):
        raise ValueError(f"write_html: {len(runs)} runs given, 1 to {len(COLORS)} supported")
    if len({_name(r.label) for r in runs}) != len(runs):
        raise ValueError(f"write_html: run labels {[r.label for r in runs]} are not distinct")
    sk = robot.skeleton
    times = key_times(runs, key_rate)
    meshes, _ = within_budget(sk.meshes, MESH_TRIANGLES, sk.length)
    meshes = tuple(m for m in meshes if len(m.faces))
    tracks = [_track(run, robot, times) for run in runs]
    pts = np.vstack([np.vstack([tr["path"], tr["ee"]]) for tr in tracks]
                    + [sk.base_corners(robot.model_q(r.q[0])) for r in runs])
    if spacing is None:
        spacing = float(np.ptp(pts[:, 0]) + 0.25 * sk.length)

    vis.delete()
    anim = Animation(default_framerate=1)  # one "frame" = one simulated second
    moving = sorted({sk.base.joint, *sk.joints, *(m.joint for m in meshes)})
    for k, (run, tr) in enumerate(zip(runs, tracks)):
        root = vis["runs"][_name(run.label)]
        _draw_robot(root, sk, meshes, COLORS[k], tr)
        _animate(anim, root, times, moving, tr)
    _frame_the_row(vis, runs, pts, spacing)
    vis.set_animation(anim, play=True, repetitions=1)
    return len(times), meshes


def _track(run: Run, robot: Robot, times: np.ndarray) -> dict:
    """What a run's robot does at the key ``times``: joint poses and end effector, and its
    end-effector path (and the desired one) over the whole run."""
    robot.check(run)
    q = robot.model_q(run.q[run.indices(times)])
    _, path, path_des = robot.end_effector_paths(run, PATH_SAMPLES)
    sk = robot.skeleton
    return {"poses": [sk.joint_poses(qk) for qk in q], "ee": sk.end_effector_path(q),
            "path": path, "path_des": path_des}


def _draw_robot(root, sk, meshes: tuple, color: int, track: dict) -> None:
    """One run's robot under ``root`` in its colour, in its rest pose: base box, joint spheres,
    sticks, link meshes, end effector, inertial axes and the end-effector paths."""
    import meshcat.geometry as g
    radius = 0.012 * sk.length
    sticks = [sk.sticks[i] for i in sk.bare]
    solid = g.MeshLambertMaterial(color=color)
    base = root[f"joint{sk.base.joint}"]["box"]
    base.set_object(g.Box(sk.base.size.tolist()),
                    g.MeshLambertMaterial(color=color, opacity=0.55, transparent=True))
    base.set_transform(_homogeneous(sk.base.placement))
    for j in sorted({s.joint for s in sticks}):
        root[f"joint{j}"]["sphere"].set_object(g.Sphere(1.6 * radius),
                                               g.MeshLambertMaterial(color=0x333333))
    for i, s in enumerate(sticks):
        node = root[f"joint{s.joint}"][f"stick{i}"]
        node.set_object(g.Cylinder(float(np.linalg.norm(s.end - s.start)), radius), solid)
        node.set_transform(_stick_transform(s.start, s.end))
    for i, m in enumerate(meshes):
        node = root[f"joint{m.joint}"][f"mesh{i}"]
        node.set_object(g.TriangularMeshGeometry(m.vertices, m.faces), solid)
        node.set_transform(_homogeneous(m.placement))
    root["ee"].set_object(g.Sphere(1.8 * radius), g.MeshLambertMaterial(color=0x222222))
    root["inertial_axes"].set_object(g.triad(0.5))  # this run's inertial frame, 0.5 m
    root["path"].set_object(g.Line(g.PointsGeometry(track["path"].T),
                                   g.LineBasicMaterial(color=color, linewidth=2)))
    if track["path_des"] is not None:
        root["path_des"].set_object(g.Line(g.PointsGeometry(track["path_des"].T),
                                           g.LineBasicMaterial(color=0x555555)))


def _animate(anim, root, times: np.ndarray, moving: list, track: dict) -> None:
    """Keyframes of one run: the ``moving`` joints' poses and the end effector at ``times``."""
    from meshcat import transformations as tf
    for n, t in enumerate(times):
        with anim.at_frame(root, float(t)) as frame:
            for j in moving:
                frame[f"joint{j}"].set_transform(_homogeneous(track["poses"][n][j]))
            frame["ee"].set_transform(tf.translation_matrix(track["ee"][n]))


def _frame_the_row(vis, runs: list[Run], pts: np.ndarray, spacing: float) -> None:
    """Runs side by side, ``spacing`` apart along x, and a camera that sees the whole row.

    Seen from the front (-y) and above, 40 deg vertical field of view (meshcat's 75 deg
    distorts), far enough for the row of runs to fit. meshcat's orbit controls always aim at
    the page's origin, so the whole inertial world (runs, grid, axes) is shifted to put there
    a point 14 % of the row right of its middle: the row then sits left of meshcat's panel (top
    right)."""
    from meshcat import transformations as tf
    offsets = [np.array([(k - (len(runs) - 1) / 2) * spacing, 0.0, 0.0])
               for k in range(len(runs))]
    width = float(np.ptp(pts[:, 0]) + spacing * (len(runs) - 1))
    height = float(np.ptp(pts[:, 2]))
    shift = -((pts.min(axis=0) + pts.max(axis=0)) / 2 + [0.14 * width, 0.0, 0.0])
    for k, run in enumerate(runs):
        vis["runs"][_name(run.label)].set_transform(tf.translation_matrix(offsets[k] + shift))
    vis["/Grid"].set_transform(tf.translation_matrix(shift))
    vis["/Axes"].set_property("visible", False)  # each run has its own inertial axes
    direction = np.array([0.12, -1.0, 0.5]) / np.linalg.norm([0.12, -1.0, 0.5])
    eye = 1.3 * max(width, 1.5 * height) * direction
    camera = vis["/Cameras/default/rotated/<object>"]
    # the camera sits in meshcat's y-up frame "rotated" (Rx(90 deg)): world (x, y, z) -> (x, z, -y)
    camera.set_property("position", [eye[0], eye[2], -eye[1]])
    camera.set_property("fov", 40)


def _overlay(runs: list[Run], title: str, n_commands: int, duration: float) -> str:
    legend = "".join(
        f'<div><span style="color:{_hex(c)}">&#9632;</span> {html.escape(r.label)}</div>'
        for r, c in zip(runs, COLORS))
    config = json.dumps({"commands": n_commands, "duration": duration})
    return (
        '<div id="viewer-overlay" style="position:absolute;left:12px;top:10px;'
        'font:14px sans-serif;color:#222;background:rgba(255,255,255,0.75);padding:6px 10px;'
        'border-radius:4px;pointer-events:none">'
        f'<div style="font-weight:bold">{html.escape(title)}</div>{legend}'
        '<div id="viewer-clock" style="font:16px monospace;margin-top:4px">t = 0.00 s</div>'
        '<div style="font-size:11px;color:#555">runs left to right along x; end-effector path: '
        'grey desired, coloured actual<br>drag: orbit, wheel: zoom, right-drag: pan; '
        'play, pause, time: panel at the right</div></div>\n'
        f'<script>window.viewerConfig = {config};</script>\n'
        f'<script>\n{_READY_SCRIPT.read_text()}</script>\n')


def write_html(runs: list[Run], robot: Robot, out: Path | str, title: str | None = None,
               spacing: float | None = None, key_rate: float = 10.0, vis=None) -> PageInfo:
    """Write the interactive page of ``runs`` (side by side) to ``out``; see the module doc.

    ``vis``: the meshcat Visualizer to build the scene in (default ``visualizer()``); its
    scene is cleared first."""
    tic = _time.perf_counter()
    vis = vis if vis is not None else visualizer()
    keys, meshes = build_scene(vis, runs, robot, spacing, key_rate)
    page = vis.static_html()
    n_commands = page.count('fetch("data:')
    duration = max(r.time[-1] for r in runs)
    title = title or " vs ".join(r.label for r in runs)
    page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(title)}</title>", 1)
    head, sep, tail = page.rpartition("</body>")
    if not sep:
        raise RuntimeError("meshcat's static_html() returned a page without </body>")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, head + _overlay(runs, title, n_commands, duration) + sep + tail)
    return PageInfo(out, out.stat().st_size, keys, _time.perf_counter() - tic, len(meshes),
                    sum(len(m.faces) for m in meshes))
