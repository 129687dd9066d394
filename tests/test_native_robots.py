"""Native FMUs for real robots, each built from its robot file with one command.

    python -m native.build --robot FILE --out DIR      (the pythonfmu twins first, in DIR/python)

For UR5 and Panda (example-robot-data, Panda's fingers locked), the 2-joint planar arm
(spacerobot/data/planar_arm.toml, an unaligned joint axis) and the paper's arm as URDF
(spacerobot/data/paper_arm.toml), and the two dual-arm presets (dual_paper.toml: two paper arms,
nq = 12; dual_ur5.toml: two UR5 arms, nq = 18): fmpy validates both builds with 0 problems; each native FMU
computes what its twin computes on fixed random inputs and through the master (6 s closed
loop, FSMC and SMC); each runs under ``env -i`` in the C host. The binaries are those of
``make native``: a robot is data (resources/native/), so these builds compile nothing.

Tolerances. Both builds make the same pinocchio model (spacerobot/robot_table.py checks the
table rebuilds build_model's model exactly) and run the same algorithms in the same
floating-point order (docs/fmus.md, "The native FMUs"), with the wheel's pinocchio against our
compile of the same pinocchio headers: on this machine every number is equal to the bit, and
the tests assert that (``assert_array_equal``). The C host calls the FMU as fmpy's simulateCS
does, so its CSV (written with %.17g, which round-trips) must equal fmpy's run bit for bit too.
A refused robot is refused at build time, in one line, and nothing is zipped.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

import cosim
from native import build as native_build
from native_helpers import MODELS, ROOT, native_dir  # noqa: F401
from study.example import erd_robot_file, erd_robots

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
DATA = ROOT / "spacerobot" / "data"
ROBOTS = ["ur5", "panda", "planar_arm", "paper_arm", "dual_paper", "dual_ur5"]
HOST = ROOT / "build" / "hosts" / "fmi2host"
STEP, STEPS = 1e-3, 20
#: the inputs of each block (the cross-check's groups); Trajectory and Disturbance have none
INPUTS = {"Plant": ("u", "d"), "Controller": ("q", "qd", "q_des", "qd_des", "qdd_des")}


def robot_file(name: str, folder: Path) -> Path:
    if name == "dual_ur5" and erd_robots() is None:
        pytest.skip("example-robot-data is not installed (pip install '.[test]')")
    if name in ("ur5", "panda"):
        if erd_robots() is None:
            pytest.skip("example-robot-data is not installed (pip install '.[test]')")
        return erd_robot_file(folder, name, tf=2.0)
    return DATA / f"{name}.toml"


@pytest.fixture(scope="module", params=ROBOTS)
def built(request, native_dir, tmp_path_factory):  # noqa: F811
    """(native folder, twin folder) of one robot, built with the one command."""
    tmp = tmp_path_factory.mktemp(request.param)
    out = tmp / "native"
    proc = subprocess.run([sys.executable, "-m", "native.build", "--robot",
                           str(robot_file(request.param, tmp)), "--out", str(out), "--jobs", "2"],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "Building CXX" not in proc.stdout  # the binaries of `make native`, reused
    return out, out / "python"


def variant(folder: Path, case: str) -> str:
    """``fsmc``/``smc``, or the nominal case of a robot file with the paper's cases."""
    with zipfile.ZipFile(folder / "SpaceRobot.ssp") as z:
        return case if f"{case}.ssd" in z.namelist() else f"{case}-nominal"


def inputs(fmu: Path, seed: int) -> np.ndarray | None:
    """Random but fixed inputs for every Real input of ``fmu``, held over STEPS steps."""
    md = read_model_description(str(fmu))
    names = [v.name for v in md.modelVariables if v.causality == "input"]
    if not names:
        return None
    rng = np.random.default_rng(seed)
    t = np.arange(STEPS + 1) * STEP
    signal = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in names])
    signal["time"] = t
    for n in names:
        scale = 0.2 if n.startswith(("q.", "q_des.")) else 1.0
        signal[n] = rng.uniform(-scale, scale, len(t))
    return signal


def outputs(fmu: Path) -> list[str]:
    return [v.name for v in read_model_description(str(fmu)).modelVariables
            if v.causality == "output"]


def run(fmu: Path, signal) -> np.ndarray:
    return simulate_fmu(str(fmu), start_time=0.0, stop_time=STEPS * STEP, step_size=STEP,
                        output_interval=STEP, input=signal, output=outputs(fmu))


@pytest.mark.parametrize("model", MODELS)
def test_both_builds_validate_with_zero_problems(built, model):
    native, python = built
    assert validate_fmu(str(native / f"{model}.fmu")) == []
    assert validate_fmu(str(python / f"{model}.fmu")) == []


@pytest.mark.parametrize("model", MODELS)
def test_native_equals_twin_on_fixed_random_inputs(built, model):
    native, python = built
    signal = inputs(python / f"{model}.fmu", seed=24)
    ours, theirs = run(native / f"{model}.fmu", signal), run(python / f"{model}.fmu", signal)
    assert ours.dtype.names == theirs.dtype.names
    for name in theirs.dtype.names:
        np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)
    if model == "Plant":  # the inputs moved the robot: the comparison is not of constants
        assert np.ptp(theirs[theirs.dtype.names[7]]) > 0


@pytest.mark.parametrize("case", ["fsmc", "smc"])
def test_closed_loop_through_the_master_native_equals_twin(built, case):
    native, python = built
    theirs = cosim.simulate(python / "SpaceRobot.ssp", variant=variant(python, case), stop=6.0)
    ours = cosim.simulate(native / "SpaceRobot.ssp", variant=variant(python, case), stop=6.0)
    assert ours.keys() == theirs.keys()
    for key in theirs:
        np.testing.assert_array_equal(ours[key], theirs[key], err_msg=f"{case} {key}")
    joint = next(k for k in theirs if k.startswith("Plant.q.") and k[8:] not in
                 ("x", "y", "z", "phi", "theta", "psi"))
    assert theirs[joint][-1] != theirs[joint][0]  # it moved


def test_native_free_flight_conserves_momentum_and_energy(built):
    """Native Plant, zero inputs, 10 s from its start state with rates on every coordinate
    (0.05 on the base, 0.3 rad/s or m/s on the joints), 1 ms steps: linear momentum, angular
    momentum about the system CoM and kinetic energy drift <= 1e-9 relative (max over the run
    / initial max-norm). As tests/test_physics_conservation.py argues for the twin: RK4's
    error at 1 ms is ~1e-12 for such motion, any non-conservative term shows at 1e-6 or more."""
    native, _ = built
    fmu = native / "Plant.fmu"
    md = read_model_description(str(fmu))
    rates = {v.name: (0.05 if k < 6 else 0.3) for k, v in
             enumerate(v for v in md.modelVariables if v.name.startswith("qd0."))}
    out = ["kinetic_energy"] + [f"{g}.{a}" for g in ("momentum", "angular_momentum") for a in "xyz"]
    r = simulate_fmu(str(fmu), start_time=0.0, stop_time=10.0, step_size=1e-3,
                     output_interval=1e-2, start_values=rates, output=out)
    for group in ("kinetic_energy", "momentum", "angular_momentum"):
        v = np.stack([r[n] for n in out if n.split(".")[0] == group], axis=1)
        drift = np.max(np.abs(v - v[0])) / np.max(np.abs(v[0]))
        assert drift <= 1e-9, (group, drift)


@pytest.fixture(scope="module")
def c_host() -> Path:
    built = subprocess.run(["bash", str(ROOT / "tests" / "hosts" / "build.sh"), str(HOST)],
                           capture_output=True, text=True, timeout=600)
    if built.returncode != 0 or not HOST.is_file():
        pytest.skip("the C host could not be built: " + (built.stderr or built.stdout).strip())
    return HOST


@pytest.mark.parametrize("model", MODELS)
def test_each_native_fmu_runs_under_env_i_in_the_c_host(built, c_host, model, tmp_path):
    native, _ = built
    fmu = native / f"{model}.fmu"
    signal = inputs(fmu, seed=5)
    cmd = [str(c_host), "--start-time", "0.0", "--stop-time", repr(STEPS * STEP),
           "--output-interval", repr(STEP), "--output-file", str(tmp_path / "out.csv")]
    if signal is not None:
        names = signal.dtype.names
        rows = [",".join(repr(float(r[n])) for n in names) for r in signal]
        (tmp_path / "in.csv").write_text(",".join(f'"{n}"' for n in names) + "\n"
                                         + "\n".join(rows) + "\n")
        cmd += ["--input-file", str(tmp_path / "in.csv")]
    proc = subprocess.run([*cmd, str(fmu)], env={"TMPDIR": str(tmp_path)}, cwd=tmp_path,
                          capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    host = read_csv(str(tmp_path / "out.csv"))
    ours = run(fmu, signal)
    for name in ours.dtype.names:
        np.testing.assert_array_equal(host[name], ours[name], err_msg=name)


def test_the_fmus_carry_their_robot_table(built):
    native, _ = built
    with zipfile.ZipFile(native / "Plant.fmu") as z:
        text = z.read("resources/native/robot.txt").decode()
        assert "resources/native/robot.json" in z.namelist()
    md = read_model_description(str(native / "Plant.fmu"))
    joints = [line.split()[2] for line in text.splitlines() if line.startswith("joint ")]
    assert [f"q.{j}" for j in joints] == [v.name for v in md.modelVariables
                                           if v.name.startswith("q.")][6:]


@pytest.fixture(scope="module")
def limit_messages(tmp_path_factory, native_dir):  # noqa: F811
    """The limit warnings of the planar arm's Plant, native and twin, its elbow (limit 2.0 rad)
    started at 1.95 rad moving at 2 rad/s."""
    out = tmp_path_factory.mktemp("limits") / "native"
    assert native_build.main(["--robot", str(DATA / "planar_arm.toml"), "--out", str(out),
                              "--only", "Plant"]) == 0
    messages = {}
    for label, fmu in (("native", out / "Plant.fmu"), ("python", out / "python" / "Plant.fmu")):
        seen = []
        simulate_fmu(str(fmu), start_time=0.0, stop_time=0.1, step_size=0.01, output_interval=0.01,
                     start_values={"q0.elbow": 1.95, "qd0.elbow": 2.0}, debug_logging=True,
                     logger=lambda c, i, status, cat, msg, seen=seen: seen.append((status, msg.decode())))
        messages[label] = [m for m in seen if "outside its limits" in m[1]]
    return messages


def test_a_joint_leaving_its_limits_is_reported_once_with_the_twins_text(limit_messages):
    """Plant._report_limits, natively: one warning when the joint leaves its limits, the text of
    fmus/plant/plant.py with the limits as Python floats."""
    assert limit_messages["native"] == [
        (1, "Plant: t = 0.03 s: joint elbow = 2.009595277292938 rad is outside its limits [-2.0, 2.0]")]
    assert [m[1].split(" is outside")[0] for m in limit_messages["python"]] == \
        [m[1].split(" is outside")[0] for m in limit_messages["native"]]


def test_the_twins_limit_warning_reads_as_the_natives(limit_messages):
    assert limit_messages["python"] == limit_messages["native"]


# -- refused at build time ----------------------------------------------------------------------
def _refused(capsys, out: Path, argv: list[str]) -> str:
    assert native_build.main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert not list(out.glob("*.fmu"))  # nothing zipped
    return err


def test_a_joint_kind_the_table_cannot_hold_is_refused_at_build_time(tmp_path, capsys, monkeypatch):
    from spacerobot import robot_table
    monkeypatch.setattr(robot_table, "_URDF_KINDS", {"prismatic": "prismatic"})  # no revolute
    robot = DATA / "planar_arm.toml"
    err = _refused(capsys, tmp_path / "out", ["--robot", str(robot), "--only", "Plant"])
    assert err == (f"native build: {robot}: joint 'shoulder': kind 'revolute' is not in the robot "
                   "table's format (revolute, continuous, prismatic)")


def test_a_table_that_fails_its_own_check_is_refused_at_build_time(tmp_path, capsys, monkeypatch):
    from spacerobot import robot_table
    lower = robot_table.robot_table

    def planted(desc, source=None):
        table = lower(desc, source)
        table["joints"][1]["axis"] = "RX"  # a wrong lowering
        return table
    monkeypatch.setattr(robot_table, "robot_table", planted)
    robot = DATA / "planar_arm.toml"
    err = _refused(capsys, tmp_path / "out", ["--robot", str(robot), "--only", "Plant"])
    assert err == (f"native build: {robot}: the robot table does not reproduce the model: "
                   "joint elbow: kind or parent differs")


def test_a_missing_robot_file_is_one_line(tmp_path, capsys):
    err = _refused(capsys, tmp_path / "out", ["--robot", str(tmp_path / "nope.toml")])
    assert err == f"native build: {tmp_path / 'nope.toml'}: no such robot file"


def test_a_bad_robot_file_is_one_line_in_the_loaders_words(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((DATA / "planar_arm.toml").read_text().replace("planar_arm.urdf", "gone.urdf"))
    err = _refused(capsys, tmp_path / "out", ["--robot", str(bad)])
    assert err.startswith(f"native build: {bad}: {tmp_path / 'gone.urdf'}: no such URDF file")


@pytest.mark.skipif(shutil.which("c++") is None and shutil.which("g++") is None,
                    reason="no C++ compiler")
def test_the_binaries_are_the_same_for_every_robot(built, native_dir):  # noqa: F811
    native, _ = built
    for model in MODELS:
        with zipfile.ZipFile(native / f"{model}.fmu") as a, \
                zipfile.ZipFile(native_dir / f"{model}.fmu") as b:
            so = f"binaries/linux64/{model}.so"
            assert a.read(so) == b.read(so)


def test_the_robot_floor_is_the_master_bit_for_bit(built, native_dir, tmp_path):  # noqa: F811
    """make bench's floor of any robot (native_robot_floor: the same cores, no FMI) computes
    the final state of our master's fsmc run on the robot's native FMUs, bit for bit (the same
    operations in the same order), so the benchmark's ratio compares equal work."""
    from verification.native_bench import robot_floor
    native, _ = built
    binary = native_dir / "native_robot_floor"
    if not binary.is_file():
        pytest.skip(f"{binary} is not built (make native)")
    ssd = variant(native, "fsmc")
    if ssd != "fsmc":
        pytest.skip("a robot file with the paper's variants: the floor runs the robot's fsmc")
    _, _, state = robot_floor(binary, native, 1.0, STEP, work=tmp_path)
    r = cosim.simulate(native / "SpaceRobot.ssp", variant="fsmc", stop=1.0, step=STEP)
    names = [v.name.split(".", 1)[1] for v in read_model_description(
        str(native / "Plant.fmu")).modelVariables if v.name.startswith("q.")]
    final = [float(r[f"Plant.{g}.{c}"][-1]) for g in ("q", "qd") for c in names]
    assert final == state
