"""The viewers: what they draw (against the numpy DH kinematics), the GIF, the HTML page, and the
page in a real browser (headless Chromium, skipped when none is installed).

Two robots: the paper's (base + 3 links) and a 1-link robot built here, so nothing may assume
the paper's sizes. Runs are synthetic (a quintic reference and a decaying deviation) and go
through a real CsvRecorder file, the format ``python -m cosim run`` writes. A third robot has
the geometry of its URDF: example-robot-data's Panda on the paper's base, its runs from the
monolithic closed loop (``spacerobot.simulation``, 1 s; no FMU is built).
"""
from __future__ import annotations

import io
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from cosim.recorder import CsvRecorder
from spacerobot import kinematics, variants
from spacerobot.robot import DH, Link, RigidBody, RobotDescription, load, nominal
from spacerobot.simulation import simulate
from spacerobot.trajectory import quintic
from viewer import Robot, Skeleton, animate, frame_times, load_run, run_from_columns
from viewer.__main__ import main as viewer_main
from viewer.browser import Browser, find_chromium
from viewer.meshes import decimate, urdf_meshes
from viewer.page import key_times, write_html
from viewer.report import write_motion
from viewer.skeleton import BOX_FACES
from study.example import erd_robot_file, erd_robots

DEG = np.pi / 180
BASE = ("x", "y", "z", "phi", "theta", "psi")
#: matplotlib's tab:blue and tab:orange: the colours of the first two runs (GIF and page)
RUN_RGB = np.array([[31, 119, 180], [255, 127, 14]])
PAPER_ARM = Path(__file__).resolve().parent.parent / "spacerobot" / "data" / "paper_arm.toml"
ERD = erd_robots()
needs_erd = pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed "
                               "(pip install '.[test]')")


def one_link() -> RobotDescription:
    """A 1-link robot: anisotropic base, joint mounted off-centre (x and z)."""
    return RobotDescription(base=RigidBody(80.0, (10.0, 12.0, 14.0)), mount=(0.4, 0.0, 0.3),
                            links=(Link(RigidBody(5.0, (0.01, 0.4, 0.4)), com=(-0.6, 0.0, 0.0),
                                        dh=DH(0.0, 1.2, 0.0)),))


ROBOTS = {"paper": nominal, "one-link": one_link}


def names(desc) -> list[str]:
    return list(BASE) + [f"th{i}" for i in range(1, desc.n_joints + 1)]


def synthetic_columns(desc, deviation: float, stop: float = 10.0, step: float = 0.05) -> dict:
    """``read_csv``-style columns: q_des a quintic over [0, 2 stop / 3], q = q_des + a decaying
    deviation (m, rad); the arm swings by 30 to 70 deg per joint."""
    n = desc.n_joints
    q0 = np.r_[0.11, 0.2, -0.3, 5 * DEG, 20 * DEG, 10 * DEG, np.full(n, 10 * DEG)]
    q1 = np.r_[np.zeros(6), np.resize([40 * DEG, 80 * DEG, -30 * DEG], n)]
    t = np.arange(int(round(stop / step)) + 1) * step
    q_des = np.array([quintic(tk, q0, q1, 0.0, 2 * stop / 3)[0] for tk in t])
    q = q_des + deviation * np.exp(-t)[:, None]
    cols = {"time": t}
    cols.update({f"Plant.q.{c}": q[:, i] for i, c in enumerate(names(desc))})
    cols.update({f"Trajectory.q_des.{c}": q_des[:, i] for i, c in enumerate(names(desc))})
    return cols


def write_csv(path: Path, columns: dict) -> Path:
    """Write ``columns`` as a recorded run with the master's CSV recorder."""
    rec = CsvRecorder(path)
    keys = [k for k in columns if k != "time"]
    rec.open(keys, [""] * len(keys))
    for k, t in enumerate(columns["time"]):
        rec.record(float(t), np.array([columns[c][k] for c in keys]))
    rec.close({"complete": True})
    return path


def pair(desc, stop=10.0):
    return [run_from_columns(synthetic_columns(desc, 0.05, stop), "fsmc"),
            run_from_columns(synthetic_columns(desc, -0.03, stop), "smc")]


# -- what is drawn ------------------------------------------------------------------------
@pytest.mark.parametrize("which", ROBOTS)
def test_sticks_join_the_dh_frames_of_the_numpy_kinematics(which):
    """Two methods: the sticks (pinocchio model, chain order) run from DH frame i-1 to DH frame
    i of spacerobot.kinematics (plain numpy, paper order); atol 1e-12 m (round-off of a few
    4x4 products of metre-sized numbers)."""
    desc = ROBOTS[which]()
    robot = Robot.from_description(desc)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = np.r_[rng.uniform(-1, 1, 3), rng.uniform(-1.2, 1.2, 3),
                  rng.uniform(-np.pi, np.pi, desc.n_joints)]
        origins = np.array([f[:3, 3] for f in kinematics.frame_transforms(desc, q)[1:]])
        expected = np.stack([origins[:-1], origins[1:]], axis=1)
        np.testing.assert_allclose(robot.skeleton.stick_points(robot.model_q(q)), expected,
                                   atol=1e-12)
        np.testing.assert_allclose(robot.skeleton.end_effector(robot.model_q(q)),
                                   kinematics.end_effector_position(desc, q), atol=1e-12)


def test_skeleton_of_any_pinocchio_model_joins_its_joint_and_frame_origins():
    """Not built by spacerobot: pinocchio's sample arm (its last frame is a BODY frame). Every
    stick starts at its joint's origin and ends at a child joint's or a frame's origin."""
    model = pin.buildSampleModelManipulator()
    sk = Skeleton(model)
    assert sk.sticks and sk.model.frames[sk.ee_frame].name == "effector_body"
    q = pin.randomConfiguration(model)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    origins = np.array([m.translation for m in data.oMi] + [m.translation for m in data.oMf])
    for stick, (a, b) in zip(sk.sticks, sk.stick_points(q)):
        np.testing.assert_allclose(a, data.oMi[stick.joint].translation, atol=1e-12)
        assert np.min(np.linalg.norm(origins - b, axis=1)) < 1e-12


def _corners_in_base_frame(desc, q):
    robot = Robot.from_description(desc)
    world = robot.skeleton.base_corners(robot.model_q(q))
    base = kinematics.base_transform(q)
    return (world - base[:3, 3]) @ base[:3, :3]


def test_paper_base_is_the_1_m_cube_with_the_arm_on_its_top_face():
    """Inertia 30 kg m^2 about each axis at 100 kg is a 1.34 m cube; scaled so the mount
    (0, 0, 0.5) m is on the surface, it is the 1 m cube, in the base's attitude."""
    q = np.r_[0.3, -0.2, 0.1, 0.4, -0.3, 1.1, 0.0, 0.0, 0.0]
    local = _corners_in_base_frame(nominal(), q)
    np.testing.assert_allclose(np.abs(local), 0.5, atol=1e-12)


def test_one_link_base_has_the_proportions_of_its_inertia_and_its_mount_on_the_surface():
    """Uniform box of inertia (10, 12, 14) kg m^2 at 80 kg: sides^2 = 6 (sum - 2 I) / m =
    (1.2, 0.9, 0.6) m^2, scaled so the mount (0.4, 0, 0.3) m lies on the top face."""
    desc = one_link()
    half = np.abs(_corners_in_base_frame(desc, np.r_[0.1, 0.2, 0.3, 0.2, 0.1, -0.4, 0.0])).max(0)
    expected = np.sqrt([1.2, 0.9, 0.6]) / 2
    np.testing.assert_allclose(half, expected * 0.3 / expected[2], rtol=1e-12)


def test_box_faces_are_the_six_faces():
    """Each face: 4 corners that share one coordinate sign, all 6 (axis, sign) pairs once."""
    signs = np.array([[(k >> b & 1) for b in range(3)] for k in range(8)])
    found = set()
    for face in BOX_FACES:
        same = [(b, int(signs[face[0], b])) for b in range(3)
                if len({int(signs[c, b]) for c in face}) == 1]
        assert len(same) == 1 and len(set(face)) == 4, face
        found.add(same[0])
    assert len(found) == 6


# -- the robot's meshes -------------------------------------------------------------------
@pytest.fixture(scope="module")
def panda(tmp_path_factory):
    """example-robot-data's Panda on the paper's base (study.example's robot file; every joint
    from 0 to 0.5 rad in 1 s) and its viewer Robot."""
    desc = load(erd_robot_file(tmp_path_factory.mktemp("panda"), "panda", tf=1.0))
    return desc, Robot.from_description(desc)


@pytest.fixture(scope="module")
def panda_runs(panda):
    """FSMC and SMC on the Panda, 1 s at h = 1 ms, by the monolithic closed loop."""
    desc, _ = panda
    coords = [c.name for c in desc.coordinates()]
    runs = []
    for case in ("fsmc", "smc"):
        out = simulate(variants.closed_loop(case, desc=desc), stop=1.0, step=1e-3)
        columns = {"time": out["time"]}
        for prefix, key in (("Plant.q.", "q"), ("Trajectory.q_des.", "q_des")):
            columns.update({prefix + c: out[key][:, i] for i, c in enumerate(coords)})
        runs.append(run_from_columns(columns, case))
    return runs


def _links_with_a_visual_mesh(urdf_path) -> list[str]:
    root = ET.parse(urdf_path).getroot()
    return [link.get("name") for link in root.iter("link")
            if link.find("visual/geometry/mesh") is not None]


@needs_erd
def test_panda_meshes_and_sticks_sit_in_the_urdf_link_frames(panda):
    """Two routes to each mesh's world pose: the viewer's (the core's model: base chain, the
    arm's joints from the URDF, fingers locked; ``Skeleton.mesh_poses``) and pinocchio's own
    URDF model and visual geometry (``updateGeometryPlacements``, fingers at 0) on the base
    pose of the numpy kinematics and the mount. Same for the sticks' start points (the joint
    origins). One mesh per URDF link with a visual mesh (11). atol 1e-12 m (products of a few
    metre-sized poses, rounding only)."""
    desc, robot = panda
    sk = robot.skeleton
    links = _links_with_a_visual_mesh(desc.arm.path)
    assert len(links) == 11 == len(sk.meshes)
    assert sorted(m.name.rsplit("_", 1)[0] for m in sk.meshes) == sorted(links)
    model = pin.buildModelFromUrdf(desc.arm.path)
    geom = pin.buildGeomFromUrdf(model, desc.arm.path, pin.GeometryType.VISUAL,
                                 package_dirs=[str(ERD.parent.parent)])
    data, gdata = model.createData(), geom.createData()
    arm = [c.name for c in desc.coordinates()[6:]]
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = np.r_[rng.uniform(-1, 1, 3), rng.uniform(-1.2, 1.2, 3), rng.uniform(-2, 2, len(arm))]
        q_urdf = pin.neutral(model)
        for name, value in zip(arm, q[6:]):
            q_urdf[model.idx_qs[model.getJointId(name)]] = value
        pin.forwardKinematics(model, data, q_urdf)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        mount = pin.SE3(kinematics.base_transform(q)) * pin.SE3(np.eye(3), np.array(desc.mount))
        for m, pose in zip(sk.meshes, sk.mesh_poses(robot.model_q(q))):
            np.testing.assert_allclose(
                pose.homogeneous, (mount * gdata.oMg[geom.getGeometryId(m.name)]).homogeneous,
                atol=1e-12, err_msg=m.name)
        for stick, (start, _) in zip(sk.sticks, sk.stick_points(robot.model_q(q))):
            joint = model.getJointId(sk.model.names[stick.joint])
            np.testing.assert_allclose(start, mount.act(data.oMi[joint].translation), atol=1e-12)
    assert sk.bare == []  # every arm joint carries a mesh: no stick is drawn


def test_a_robot_without_meshes_keeps_its_sticks():
    """The paper's arm as URDF has no visual: no mesh, every stick drawn (capsules)."""
    desc = load(PAPER_ARM)
    robot = Robot.from_description(desc)
    assert urdf_meshes(desc, robot.skeleton.model) == () == robot.skeleton.meshes
    assert robot.skeleton.bare == list(range(len(robot.skeleton.sticks))) == [0, 1, 2]
    assert Robot.from_description().skeleton.meshes == ()


def test_decimate_merges_the_vertices_of_a_cell_and_keeps_the_surface():
    """A UV sphere of radius 1 m (7 200 triangles) in cells of 0.2 m: a fifth or less, every
    vertex within a cell diagonal of the sphere, none degenerate, repeated or unused."""
    lat, lon = np.linspace(0, np.pi, 31), np.linspace(0, 2 * np.pi, 120, endpoint=False)
    v = np.array([[np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), np.cos(a)]
                  for a in lat for b in lon])
    idx = np.arange(len(v)).reshape(len(lat), len(lon))
    nxt = np.roll(idx, -1, axis=1)
    f = np.vstack([np.c_[idx[:-1].ravel(), idx[1:].ravel(), nxt[1:].ravel()],
                   np.c_[idx[:-1].ravel(), nxt[1:].ravel(), nxt[:-1].ravel()]])
    vd, fd = decimate(v, f, 0.2)
    assert len(f) == 7200 and 100 < len(fd) < len(f) / 5
    assert np.all(np.abs(np.linalg.norm(vd, axis=1) - 1) < 0.2 * np.sqrt(3))
    assert np.all((fd[:, 0] != fd[:, 1]) & (fd[:, 1] != fd[:, 2]) & (fd[:, 2] != fd[:, 0]))
    assert len(np.unique(np.sort(fd, axis=1), axis=0)) == len(fd)
    assert sorted(np.unique(fd)) == list(range(len(vd)))


# -- runs and their errors ----------------------------------------------------------------
def test_load_run_reads_the_recorded_csv(tmp_path):
    cols = synthetic_columns(nominal(), 0.05, stop=2.0)
    run = load_run(write_csv(tmp_path / "fsmc-nominal.csv", cols))
    assert run.label == "fsmc-nominal" and run.coordinates == tuple(names(nominal()))
    np.testing.assert_array_equal(run.q[:, 3], cols["Plant.q.phi"])
    np.testing.assert_array_equal(run.q_des[:, 8], cols["Trajectory.q_des.th3"])


def test_run_errors_name_the_source_and_the_problem(tmp_path):
    cols = synthetic_columns(one_link(), 0.05, stop=1.0)
    with pytest.raises(ValueError, match=r"^here: no Plant\.q\.\* columns"):
        run_from_columns({"time": cols["time"]}, "r", "here")
    bad = dict(cols)
    bad["Plant.q.theta"] = cols["Plant.q.theta"].copy()
    bad["Plant.q.theta"][4] = np.nan
    with pytest.raises(ValueError, match=r"^here: Plant\.q\.theta = nan at t = 0\.2 s"):
        run_from_columns(bad, "r", "here")
    with pytest.raises(ValueError, match="r: 7 Plant.q.* columns .* the robot has nq = 9"):
        Robot.from_description().check(run_from_columns(cols, "r"))
    (tmp_path / "table.csv").write_text("case,x\nfsmc,1\n")
    with pytest.raises(ValueError, match=r"table\.csv: not a recorded run CSV"):
        load_run(tmp_path / "table.csv")


def test_frame_times_end_at_the_last_sample():
    runs = pair(nominal(), stop=30.0)
    times = frame_times(runs, fps=10, speed=5)
    assert len(times) == 61 and times[0] == 0 and times[-1] == pytest.approx(30.0)
    times = frame_times(pair(nominal(), stop=2.2), fps=10, speed=5)
    np.testing.assert_allclose(times, [0, 0.5, 1.0, 1.5, 2.0, 2.2])
    assert len(key_times(runs, 10.0)) == 301


# -- the GIF ------------------------------------------------------------------------------
def _gif_frames(path: Path) -> list[np.ndarray]:
    from PIL import Image
    with Image.open(path) as im:
        assert im.info["duration"] == 100 and im.info["loop"] == 0  # 10 fps, loops
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=int))
    return frames


def _colour_mask(img: np.ndarray, rgb, tol: float = 40.0) -> np.ndarray:
    return np.linalg.norm(img - np.asarray(rgb), axis=-1) < tol


def _thick(mask: np.ndarray) -> np.ndarray:
    """Pixels whose 4 neighbours are set too: keeps the links (3.5 pt, ~4 px wide at 80 dpi)
    and drops the end-effector trail of the same colour (1.6 pt, ~2 px)."""
    m = mask.copy()
    m[1:-1, 1:-1] &= mask[:-2, 1:-1] & mask[2:, 1:-1] & mask[1:-1, :-2] & mask[1:-1, 2:]
    m[[0, -1], :] = False
    m[:, [0, -1]] = False
    return m


@pytest.mark.slow
@pytest.mark.parametrize("which", ROBOTS)
def test_gif_shows_each_run_in_its_panel_and_moving(which, tmp_path):
    """21 frames (10 s at 10 fps, 5x real time); in each panel the links (thick strokes of the
    run's colour) are drawn inside the panel, not clipped, and move between first and last
    frame."""
    desc = ROBOTS[which]()
    info = animate(pair(desc), Robot.from_description(desc), tmp_path / "m.gif")
    assert info.frames == 21 and info.duration == pytest.approx(2.1)
    assert 10_000 < info.bytes < 3_000_000
    frames = _gif_frames(info.path)
    assert len(frames) == 21
    h, w, _ = frames[0].shape
    for k, rgb in enumerate(RUN_RGB):
        panel = slice(k * w // 2, (k + 1) * w // 2)
        first, last = (_thick(_colour_mask(f[:, panel], rgb))[int(0.12 * h):]  # below label
                       for f in (frames[0], frames[-1]))
        for mask in (first, last):
            rows, cols = np.nonzero(mask)
            assert len(rows) > 50, f"panel {k}: links hardly drawn"
            assert cols.min() > 1 and cols.max() < w // 2 - 2 and rows.max() < 0.88 * h - 2, \
                f"panel {k}: links clipped"
        moved = np.count_nonzero(first & ~last) / np.count_nonzero(first)
        assert moved > 0.5, f"panel {k}: only {moved:.0%} of the links' pixels moved"


@pytest.mark.slow
@needs_erd
def test_panda_gif_and_page_draw_its_meshes(panda, panda_runs, tmp_path):
    """The Panda's page and GIF draw its 11 visual meshes (decimated: at most 30 000 triangles
    per run in the page, 3 000 per panel in the GIF) and no stick; in the GIF (21 frames: 1 s
    at 0.5x real time) each panel's robot moves between first and last frame."""
    desc, robot = panda
    n = len(_links_with_a_visual_mesh(desc.arm.path))
    page = write_html(panda_runs, robot, tmp_path / "panda.html")
    assert page.meshes == n == 11 and 10_000 < page.triangles <= 30_000
    assert page.bytes < 4_000_000
    info = animate(panda_runs, robot, tmp_path / "panda.gif", speed=0.5)
    assert info.frames == 21 and info.meshes == n and 1_000 < info.triangles <= 3_000
    assert 10_000 < info.bytes < 3_000_000
    frames = _gif_frames(info.path)
    h, w, _ = frames[0].shape
    for k in range(2):
        panel = (slice(int(0.2 * h), int(0.88 * h)), slice(k * w // 2, (k + 1) * w // 2))
        changed = np.abs(frames[0][panel] - frames[-1][panel]).sum(axis=-1) > 60
        assert np.count_nonzero(changed) > 300, f"panel {k}: the Panda did not move"


def test_animate_refuses_too_many_runs(tmp_path):
    runs = pair(nominal(), 1.0) * 3
    with pytest.raises(ValueError, match="6 runs given, 1 to 4 supported"):
        animate(runs, Robot.from_description(), tmp_path / "x.gif")


# -- the page -----------------------------------------------------------------------------
def test_page_is_written_without_a_process_or_a_socket(tmp_path, monkeypatch):
    """meshcat's own server would listen on every interface; the page is built without it."""
    import socket
    import subprocess

    import zmq

    def refuse(*args, **kwargs):
        raise AssertionError("the page must be built without a subprocess or a socket")

    monkeypatch.setattr(subprocess, "Popen", refuse)
    monkeypatch.setattr(socket.socket, "bind", refuse)
    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(zmq.Context, "socket", refuse)
    info = write_html(pair(nominal(), 1.0), Robot.from_description(), tmp_path / "v.html")
    assert info.bytes > 500_000


def test_page_is_self_contained_with_meshcat_and_its_slider(tmp_path):
    info = write_html(pair(one_link()), Robot.from_description(one_link()), tmp_path / "v.html")
    text = info.path.read_text()
    assert info.keyframes == 101 and info.bytes == len(text.encode())
    assert "<script src" not in text.replace(" ", "").lower()
    assert 'href="http' not in text and "src=\"http" not in text
    assert "new MeshCat.Viewer" in text and "time_scrubber" in text  # inlined viewer, slider
    assert text.count('fetch("data:') > 10 and "window.viewerStatus" in text


# -- the CLI and the study hook -----------------------------------------------------------
@pytest.mark.slow
def test_cli_animates_and_writes_a_page_for_any_robot(tmp_path, capsys):
    robot_toml = tmp_path / "one_link.toml"
    robot_toml.write_text(
        "[base]\nmass = 80.0\ninertia = [10.0, 12.0, 14.0]\nmount = [0.4, 0.0, 0.3]\n"
        "[[links]]\nmass = 5.0\ninertia = [0.01, 0.4, 0.4]\ncom = [-0.6, 0.0, 0.0]\n"
        "dh = { alpha = 0.0, l = 1.2, d = 0.0 }\n")
    csvs = [write_csv(tmp_path / f"{n}.csv", synthetic_columns(one_link(), d, stop=3.0))
            for n, d in (("fsmc", 0.05), ("smc", -0.03))]
    assert viewer_main(["animate", *map(str, csvs), "--robot", str(robot_toml),
                        "--out", str(tmp_path / "a.gif"), "--speed", "3"]) == 0
    assert "11 frames at 10 fps" in capsys.readouterr().out
    assert viewer_main(["html", *map(str, csvs), "--robot", str(robot_toml),
                        "--out", str(tmp_path / "a.html")]) == 0
    assert (tmp_path / "a.html").stat().st_size > 500_000
    # the paper's robot (nq = 9) on 1-link runs (nq = 7): one line, status 2
    assert viewer_main(["animate", str(csvs[0]), "--out", str(tmp_path / "b.gif")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "7 Plant.q.* columns" in err and "nq = 9" in err
    assert viewer_main(["html", str(tmp_path / "none.csv"), "--out", "x.html"]) == 2


@pytest.mark.slow
def test_write_motion_writes_and_embeds_gifs_and_pages(tmp_path):
    runs = {f"{c}-{k}": synthetic_columns(nominal(), d, stop=2.0)
            for c, d in (("fsmc", 0.05), ("smc", -0.03)) for k in ("nominal", "disturbance")}
    pairs = {k: (f"fsmc-{k}", f"smc-{k}") for k in ("nominal", "disturbance")}
    lines = write_motion(tmp_path, runs, pairs, gifs=("nominal",), jobs=2)
    md = "\n".join(lines)
    assert "](motion-nominal.gif)" in md and "motion-disturbance.gif" not in md
    assert "](viewer-nominal.html)" in md and "](viewer-disturbance.html)" in md
    assert "5 frames at 10 frames/s" in md  # 2 s at 5x real time: t = 0, 0.5, ..., 2
    for name in ("motion-nominal.gif", "viewer-nominal.html", "viewer-disturbance.html"):
        assert (tmp_path / name).stat().st_size > 10_000, name
    with pytest.raises(ValueError, match=r"gifs \['parametric'\]: not among the pairs"):
        write_motion(tmp_path, runs, pairs, gifs=("parametric",))


# -- in a real browser --------------------------------------------------------------------
def _browser_missing() -> str | None:
    if find_chromium() is None:
        return ("no Chromium binary (Debian: apt-get install chromium, as `make browser` does;"
                " or set VIEWER_CHROMIUM)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is not installed (test extra)"
    return None


PLANTED = """<!doctype html><html><body>
<script>console.error("planted error"); console.assert(false, "planted assert");
setTimeout(() => { throw new Error("planted uncaught"); }, 0);</script>
<img id="away" src="http://127.0.0.1:9/planted.png">
</body></html>"""


@pytest.mark.browser
@pytest.mark.slow
def test_the_browser_reports_what_goes_wrong_in_a_page(tmp_path):
    """A page with each kind of problem planted: an uncaught exception, console.error,
    console.assert, a request off the machine (to the discard port of the loopback: refused,
    so a log error too). Each is one line of ``problems``."""
    missing = _browser_missing()
    if missing:
        pytest.skip(missing)
    page = tmp_path / "bad.html"
    page.write_text(PLANTED)
    with Browser(size=(400, 300), timeout=30) as browser:
        browser.open(page.as_uri(), "document.getElementById('away').complete")
        browser.next_frame()
        problems = list(browser.problems)
    assert "uncaught exception: Error: planted uncaught" in problems, problems
    assert "console.error: planted error" in problems, problems
    assert any(p.startswith("console.assert:") and "planted assert" in p for p in problems)
    assert "external request: http://127.0.0.1:9/planted.png" in problems, problems
    assert any(p.startswith("log error:") and "127.0.0.1:9/planted.png" in p
               for p in problems), problems
    assert len(problems) == 5, problems


READY = "window.viewerStatus && window.viewerStatus.ready"
HIDE_UI = ("document.getElementById('viewer-overlay').style.display = 'none';"
           "viewer.gui.domElement.style.display = 'none'; true")
RUNS_VISIBLE = ("viewer.scene_tree.find(['meshcat', 'runs']).object.visible = {}; "
                "viewer.set_dirty(); true")


def _png(data: bytes) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=int)


def _scene(browser: Browser, url: str, shots: Path, name: str,
           hide: str = HIDE_UI) -> tuple[np.ndarray, np.ndarray]:
    """Screenshot of the page at ``url`` (overlay and panel hidden, and whatever the script
    ``hide`` hides) and the mask of the robots' pixels: where it differs from the same view with
    the runs hidden."""
    browser.open(url, READY)
    browser.screenshot(shots / f"{name}-page.png")  # as a person sees it
    browser.evaluate(hide)
    browser.next_frame()
    scene = _png(browser.screenshot(shots / f"{name}.png"))
    browser.evaluate(RUNS_VISIBLE.format("false"))
    browser.next_frame()
    background = _png(browser.screenshot())
    browser.evaluate(RUNS_VISIBLE.format("true"))
    browser.next_frame()
    return scene, np.abs(scene - background).sum(axis=-1) > 30


@pytest.mark.browser
@pytest.mark.slow
@pytest.mark.parametrize("which", ROBOTS)
def test_page_in_headless_chromium(which, tmp_path):
    """No console errors or external requests; at #t=0 and #t=10 (the end) both robots are on
    screen, inside the view, and have moved; meshcat's slider spans the run; play advances the
    time; a drag orbits the camera. Screenshots stay in tmp_path for a person to look at."""
    missing = _browser_missing()
    if missing:
        pytest.skip(missing)
    desc = ROBOTS[which]()
    page = write_html(pair(desc), Robot.from_description(desc), tmp_path / "v.html").path
    url = page.resolve().as_uri()
    with Browser(size=(1000, 640)) as browser:
        start, mask0 = _scene(browser, f"{url}#t=0", tmp_path, "t0")
        assert browser.evaluate("viewerStatus.time") == 0
        end, mask1 = _scene(browser, f"{url}#t=10", tmp_path, "t10")
        assert browser.evaluate("viewerStatus.time") == 10
        assert browser.evaluate("viewer.animator.duration") == pytest.approx(10.0)
        h, w, _ = start.shape
        for mask, when in ((mask0, "t = 0"), (mask1, "t = 10 s")):
            rows, cols = np.nonzero(mask)
            assert len(rows) > 0.01 * h * w, f"{when}: robots hardly visible"
            assert rows.min() > 0 and cols.min() > 0 and rows.max() < h - 1 \
                and cols.max() < w - 1, f"{when}: robots cut by the edge of the view"
            for k, rgb in enumerate(RUN_RGB):  # each run's colour where the robots are
                assert np.count_nonzero(_colour_mask(start if when == "t = 0" else end, rgb,
                                                     60) & mask) > 200, (when, k)
        robots = mask0 | mask1
        moved = np.count_nonzero((np.abs(start - end).sum(axis=-1) > 30) & robots)
        assert moved > 0.3 * np.count_nonzero(robots), "the robots did not move"

        browser.evaluate("viewer.animator.reset(); viewer.animator.play(); true")
        browser.wait_for("viewer.animator.time > 0.2", "play advances the animation")
        browser.evaluate("viewer.animator.pause(); viewer.animator.seek(0); true")
        browser.next_frame()
        before = _png(browser.screenshot())
        browser.drag((w / 2, h / 2), (w / 2 + 200, h / 2 + 40))
        browser.next_frame()
        after = _png(browser.screenshot(tmp_path / "orbited.png"))
        assert np.mean(np.abs(before - after).sum(axis=-1) > 30) > 0.05, "drag did not orbit"
        assert browser.problems == []


MESH_COUNT = ("(() => { let n = 0; viewer.scene_tree.find(['meshcat', 'runs']).object.traverse("
              "o => { if (o.isMesh && o.geometry.type === 'BufferGeometry') n += 1; }); "
              "return n; })()")
ONLY_MESHES = ("viewer.scene_tree.find(['meshcat', 'runs']).object.traverse(o => { "
               "if (o.isMesh) o.visible = o.geometry.type === 'BufferGeometry'; }); "
               "viewer.set_dirty(); true")  # hides the base box and the ball (the lines stay)


@pytest.mark.browser
@pytest.mark.slow
@needs_erd
def test_panda_page_in_headless_chromium_shows_its_meshes_moving(panda, panda_runs, tmp_path):
    """The Panda's page: no console errors or external requests; three.js holds the 11 meshes
    per run (22); with the base box and the end-effector ball hidden, the meshes are on screen
    at #t=0 and #t=1 (the end), and more than a fifth of their pixels changed between the two."""
    missing = _browser_missing()
    if missing:
        pytest.skip(missing)
    desc, robot = panda
    url = write_html(panda_runs, robot, tmp_path / "panda.html").path.resolve().as_uri()
    n = len(_links_with_a_visual_mesh(desc.arm.path))
    with Browser(size=(1000, 640)) as browser:
        shots = []
        for t in (0, 1):
            shots.append(_scene(browser, f"{url}#t={t}", tmp_path, f"panda-t{t}",
                                HIDE_UI + ";" + ONLY_MESHES))
            assert browser.evaluate(MESH_COUNT) == 2 * n
        (start, mask0), (end, mask1) = shots
        h, w, _ = start.shape
        for mask in (mask0, mask1):
            assert np.count_nonzero(mask) > 0.003 * h * w, "meshes hardly visible"
        robots = mask0 | mask1
        moved = np.count_nonzero((np.abs(start - end).sum(axis=-1) > 30) & robots)
        assert moved > 0.2 * np.count_nonzero(robots), "the Panda did not move"
        assert browser.problems == []
