"""The FMUs in a host that is not a Python program: tests/hosts/fmi2host.c, run under ``env -i``.

The C host (built by tests/hosts/build.sh, ``make c-host``) unzips an FMU, dlopens its
``binaries/linux64/<id>.so``, instantiates it with ``file://<unzipped>/resources``, steps it
with the cross-check input of fmus/<block>/crosscheck/ and writes a CSV. It calls the FMU as
fmpy's simulateCS does, so a result can equal the committed reference (written by fmpy) to the
bit. Every run gets an empty environment plus only the variables a test names: no Python on
PATH, no PYTHON* variable, nothing inherited from pytest.

* Native FMUs (build/native/<Model>.fmu from `make native`, or $FMU_NATIVE_DIR): must run with
  nothing at all. Skipped, with the reason, for each one that is not built.
* The native FMUs connected (``fmi2host --system``, the plan of verification/export_chost.py):
  our master's run on the same FMUs, bit for bit. Skipped, with the reason, without them.
* pythonfmu FMUs (built from the sources by the ``fmu_dir`` fixture): the recipe of
  docs/fmus.md ("C hosts") - libpython preloaded and the project's venv made the interpreter's
  environment - and the errors a user meets without it.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv, validate_result


pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
HOST = ROOT / "build" / "hosts" / "fmi2host"
BLOCKS = {"Plant": "plant", "Controller": "controller", "Trajectory": "trajectory",
          "Disturbance": "disturbance"}
NATIVE_DIR = Path(os.environ.get("FMU_NATIVE_DIR", ROOT / "build" / "native"))
TOL = 1e-9  # as tests/test_crosscheck.py: relative to each signal's largest magnitude
VENV = Path(sys.prefix)
SITE = Path(sysconfig.get_paths()["purelib"])
TIMEOUT = 180


# -- helpers -----------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def c_host() -> Path:
    """build/hosts/fmi2host, built (once) by tests/hosts/build.sh; skip with its message."""
    if not shutil.which("bash"):
        pytest.skip("bash is needed to run tests/hosts/build.sh")
    built = subprocess.run(["bash", str(ROOT / "tests" / "hosts" / "build.sh"), str(HOST)],
                           capture_output=True, text=True, timeout=600)
    if built.returncode != 0 or not HOST.is_file():
        pytest.skip("the C host could not be built: " + (built.stderr or built.stdout).strip())
    return HOST


def libpython() -> Path | None:
    """The shared libpython of the interpreter running the tests (the venv's base)."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and name.endswith((".so", ".so.1.0")) and (Path(libdir) / name).is_file():
            return Path(libdir) / name
    return None


@pytest.fixture(scope="session")
def libpy() -> Path:
    path = libpython()
    if path is None:
        pytest.skip(f"no shared libpython for {sys.executable} (LIBDIR "
                    f"{sysconfig.get_config_var('LIBDIR')}): a Python built without "
                    "--enable-shared cannot host pythonfmu FMUs in a C program (Debian: "
                    "apt-get install libpython3.11)")
    if VENV == Path(sys.base_prefix):
        pytest.skip("the tests do not run in a virtual environment; the recipe is for one")
    return path


def experiment(model: str) -> dict:
    folder = ROOT / "fmus" / BLOCKS[model] / "crosscheck"
    opt = {}
    for line in (folder / f"{model}_ref.opt").read_text().splitlines():
        if line.strip():
            key, value = line.split(",", 1)
            opt[key.strip()] = float(value)
    inp = folder / f"{model}_in.csv"
    return {"opt": opt, "input": inp if inp.is_file() else None, "ref": folder / f"{model}_ref.csv"}


def run_host(host: Path, fmu: Path, model: str, env: dict, tmp_path: Path, *extra: str,
             output: bool = True, launcher: tuple[str, ...] = ()) -> tuple[subprocess.CompletedProcess, Path]:
    """Run the C host on the model's cross-check experiment with exactly ``env`` (``launcher``:
    the command the host runs under, e.g. wine for tests/test_native_win64.py)."""
    exp = experiment(model)
    opt = exp["opt"]
    out = tmp_path / f"{model}_out.csv"
    cmd = [*launcher, str(host), "--start-time", repr(opt["StartTime"]), "--stop-time", repr(opt["StopTime"]),
           "--output-interval", repr(opt["StepSize"]), "--tolerance", repr(opt["RelTol"])]
    if exp["input"] is not None:
        cmd += ["--input-file", str(exp["input"])]
    if output:
        cmd += ["--output-file", str(out)]
    cmd += [*extra, str(fmu)]
    env = {"TMPDIR": str(tmp_path), **env}
    proc = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True,
                          timeout=TIMEOUT, stdin=subprocess.DEVNULL)
    return proc, out


def max_relative_difference(result: np.ndarray, reference: np.ndarray) -> dict[str, float]:
    """Per signal: max |y - y_ref| / max(1, max |y_ref|); the times must match to 1e-12 s."""
    assert len(result) == len(reference), (len(result), len(reference))
    np.testing.assert_allclose(result["time"], reference["time"], rtol=0, atol=1e-12)
    return {n: float(np.max(np.abs(result[n] - reference[n]))
                     / max(1.0, float(np.max(np.abs(reference[n])))))
            for n in reference.dtype.names if n != "time"}


def assert_matches_reference(out: Path, model: str) -> None:
    ref = read_csv(str(experiment(model)["ref"]))
    result = read_csv(str(out))
    diff = max_relative_difference(result[list(ref.dtype.names)], ref)
    assert max(diff.values()) <= TOL, diff
    assert validate_result(result, ref) == 0  # the cross-check's own tube test


def recipe(libpy: Path, how: str = "PATH") -> dict:
    """The environment of docs/fmus.md ("C hosts"), for the venv running the tests."""
    env = {"LD_PRELOAD": str(libpy)}
    if how == "PATH":  # what activating the venv does: its bin first on PATH
        env["PATH"] = f"{VENV / 'bin'}:/usr/bin:/bin"
    elif how == "PYTHONEXECUTABLE":
        env["PYTHONEXECUTABLE"] = str(VENV / "bin" / "python")
    elif how == "PYTHONPATH+cmeel":
        cmeel = SITE / "cmeel.prefix" / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" \
            / "site-packages"
        env["PYTHONPATH"] = f"{SITE}:{cmeel}"
    else:
        raise ValueError(how)
    return env


def failure(proc: subprocess.CompletedProcess) -> str:
    return f"exit status {proc.returncode}\nstdout: {proc.stdout[-2000:]}\nstderr: {proc.stderr[-4000:]}"


# -- native FMUs -------------------------------------------------------------------------------
@pytest.mark.parametrize("model", list(BLOCKS))
def test_native_fmu_in_c_host_matches_its_reference(c_host, model, tmp_path):
    fmu = NATIVE_DIR / f"{model}.fmu"
    if not fmu.is_file():
        pytest.skip(f"no native {model} FMU: {fmu} is not built (`make native` builds "
                    "build/native/; FMU_NATIVE_DIR points elsewhere)")
    proc, out = run_host(c_host, fmu, model, {}, tmp_path)  # nothing at all in the environment
    assert proc.returncode == 0, failure(proc)
    assert "Py" not in proc.stderr, proc.stderr
    assert_matches_reference(out, model)


def test_native_fmus_are_the_four_blocks():
    found = sorted(p.stem for p in NATIVE_DIR.glob("*.fmu")) if NATIVE_DIR.is_dir() else []
    if not found:
        pytest.skip(f"no native FMU built in {NATIVE_DIR}")
    assert set(found) <= set(BLOCKS), f"native FMUs without a cross-check here: {found}"


# -- pythonfmu FMUs: the recipe ----------------------------------------------------------------
@pytest.mark.parametrize("model", list(BLOCKS))
def test_pythonfmu_fmu_in_c_host_with_the_recipe(c_host, libpy, fmu_dir, model, tmp_path):
    # LD_PRELOAD=<libpython> PATH=<venv>/bin:... : the result is the cross-check reference, and
    # the host exits 0 (no heap corruption at exit: fmus/common/embedded.py).
    proc, out = run_host(c_host, fmu_dir / f"{model}.fmu", model, recipe(libpy), tmp_path)
    assert proc.returncode == 0, failure(proc)
    assert "corrupted" not in proc.stderr and "Fatal" not in proc.stderr, proc.stderr
    assert_matches_reference(out, model)


@pytest.mark.parametrize("how", ["PYTHONEXECUTABLE", "PYTHONPATH+cmeel"])
def test_pythonfmu_fmu_in_c_host_with_the_other_recipes(c_host, libpy, fmu_dir, how, tmp_path):
    proc, out = run_host(c_host, fmu_dir / "Plant.fmu", "Plant", recipe(libpy, how), tmp_path)
    assert proc.returncode == 0, failure(proc)
    assert_matches_reference(out, "Plant")


def test_the_interpreter_of_the_recipe_is_the_venv(c_host, libpy, fmu_dir, tmp_path):
    # With the venv's bin first on PATH, the embedded interpreter finds <venv>/bin/python3 as
    # its program, reads pyvenv.cfg and takes the venv's site-packages with their .pth files.
    # Shown through the FMU's own error report (a name that no environment has).
    fmu = _fmu_with_extra_import(fmu_dir / "Trajectory.fmu", "no_such_module_for_the_probe",
                                 tmp_path / "probe")
    proc, _ = run_host(c_host, fmu, "Trajectory", recipe(libpy), tmp_path, output=False)
    assert proc.returncode == 3, failure(proc)
    assert f"sys.prefix = {VENV}" in proc.stderr, proc.stderr
    assert f"site-packages = {SITE}" in proc.stderr  # a site directory: its .pth files are read


# -- pythonfmu FMUs: what a user sees otherwise ------------------------------------------------
def test_without_libpython_the_library_does_not_load(c_host, fmu_dir, tmp_path):
    proc, out = run_host(c_host, fmu_dir / "Plant.fmu", "Plant", {}, tmp_path)
    assert proc.returncode == 2, failure(proc)  # fmusim says only "Failed to load shared library"
    assert "undefined symbol: _Py_NoneStruct" in proc.stderr, proc.stderr
    assert not out.exists()


def test_the_old_recipe_pythonpath_reports_the_missing_pinocchio_with_logging_off(
        c_host, libpy, fmu_dir, tmp_path):
    # PYTHONPATH=<venv site-packages> does not read cmeel.pth, so pinocchio is not importable.
    # The FMU says so on stderr although loggingOn is false (pythonfmu's logger is silent then).
    env = {"LD_PRELOAD": str(libpy), "PYTHONPATH": str(SITE)}
    proc, out = run_host(c_host, fmu_dir / "Plant.fmu", "Plant", env, tmp_path)
    assert proc.returncode == 3, failure(proc)  # fmi2Instantiate returned NULL
    assert "Plant.fmu: cannot load its Python code: ModuleNotFoundError: No module named " \
           "'pinocchio'" in proc.stderr, proc.stderr
    assert "pip install pin" in proc.stderr and "C hosts" in proc.stderr
    assert "Fatal py exception" not in proc.stderr  # pythonfmu's own message needs logging on
    assert not out.exists()


def test_with_logging_on_pythonfmus_own_message_follows(c_host, libpy, fmu_dir, tmp_path):
    env = {"LD_PRELOAD": str(libpy)}  # the base interpreter: no pinocchio there either
    proc, _ = run_host(c_host, fmu_dir / "Plant.fmu", "Plant", env, tmp_path, "--logging-on")
    assert proc.returncode == 3, failure(proc)
    assert "No module named 'pinocchio'" in proc.stderr
    assert "[Fatal] Plant: Fatal py exception encountered: [ctor] findClass" in proc.stderr


def test_a_wrong_pythonhome_ends_the_host_process(c_host, libpy, fmu_dir, tmp_path):
    # Py_Initialize cannot find the standard library and exits the process: the host gets no
    # chance to report anything itself.
    env = {"LD_PRELOAD": str(libpy), "PYTHONHOME": str(VENV)}
    proc, out = run_host(c_host, fmu_dir / "Plant.fmu", "Plant", env, tmp_path)
    assert proc.returncode == 1, failure(proc)
    assert "Fatal Python error" in proc.stderr and "fmi2host:" not in proc.stderr, proc.stderr
    assert not out.exists()


# -- the abort at host exit ----------------------------------------------------------------------
def _fmu_with_extra_import(fmu: Path, module: str, folder: Path) -> Path:
    """The Trajectory FMU unzipped, its slave script also importing ``module`` (under the guard)."""
    return _unzip_and_edit(fmu, folder, lambda text: text.replace(
        "with _fmu_guard('Trajectory', globals()):\n",
        f"with _fmu_guard('Trajectory', globals()):\n    import {module}\n", 1))


def _unzip_and_edit(fmu: Path, folder: Path, edit) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    resources = folder / "resources"
    script = resources / ((resources / "slavemodule.txt").read_text().strip() + ".py")
    text = script.read_text()
    new = edit(text)
    assert new != text, "the staged script does not have the expected prologue"
    script.write_text(new)
    return folder


def _unguarded(fmu: Path, folder: Path) -> Path:
    """The FMU unzipped, with the guard of its staged script switched off."""
    def edit(text):
        lines = text.splitlines(keepends=True)
        i = next(i for i, line in enumerate(lines) if line.startswith("with _fmu_guard("))
        lines[i] = "if True:  # guard switched off by the test\n"
        return "".join(lines)
    return _unzip_and_edit(fmu, folder, edit)


@pytest.mark.slow
@pytest.mark.parametrize("model", list(BLOCKS))
def test_the_host_exits_cleanly_every_time(c_host, libpy, fmu_dir, model, tmp_path):
    # Before the guard, fmi2host aborted at exit with "free(): corrupted unsorted chunks" in
    # 20 of 20 runs of Trajectory, 6 of 20 of Controller (docs/fmus.md: measured counts).
    for run in range(5):
        proc, _ = run_host(c_host, fmu_dir / f"{model}.fmu", model, recipe(libpy), tmp_path,
                           output=False)
        assert proc.returncode == 0, f"run {run}: " + failure(proc)


@pytest.mark.slow
def test_without_the_guard_the_host_side_workaround_also_exits_cleanly(c_host, libpy, fmu_dir,
                                                                      tmp_path):
    # The diagnosis: calling the wrapper's exported finalizePythonInterpreter() once, before
    # exit, is what the guard arranges; a host can do it itself (fmi2host --finalize-python).
    fmu = _unguarded(fmu_dir / "Trajectory.fmu", tmp_path / "unguarded")
    for run in range(5):
        proc, _ = run_host(c_host, fmu, "Trajectory", recipe(libpy), tmp_path, "--finalize-python",
                           output=False)
        assert proc.returncode == 0, f"run {run}: " + failure(proc)


# -- system mode: the native FMUs in closed loop ---------------------------------------------------
@pytest.fixture(scope="module")
def native_ssp() -> Path:
    ssp = NATIVE_DIR / "SpaceRobot.ssp"
    if not ssp.is_file():
        pytest.skip(f"no native SSP: {ssp} is not built (`make native` builds build/native/; "
                    "FMU_NATIVE_DIR points elsewhere)")
    return ssp


@pytest.mark.parametrize("case", ["fsmc-nominal", "smc-disturbance"])
def test_native_fmus_in_closed_loop_are_our_master_bit_for_bit(c_host, native_ssp, case,
                                                              tmp_path):
    # The plan is our master's schedule (verification/export_chost.py), so the C host must make
    # the same FMI calls with the same arguments: every recorded output equal to the bit.
    # smc-disturbance sets the String mode = "SMC" and the Boolean enabled = true.
    from cosim import CoSimulation, MemoryRecorder, read_system_description
    from verification import export_chost
    stop, step = 1.0, 1e-3
    plan = export_chost.export(native_ssp, case, tmp_path / "plan", stop, step)
    columns, read_back, _ = export_chost.run(c_host, plan, tmp_path / "out.csv")  # env -i
    system = read_system_description(native_ssp, case)
    ref = CoSimulation(system).run(stop=stop, step=step, start=0.0,
                                   recorder=MemoryRecorder()).result()
    assert len(columns["time"]) == len(ref["time"]) == 1001
    differing = {k: float(np.max(np.abs(columns[k] - ref[k]))) for k in ref
                 if not np.array_equal(columns[k], ref[k])}
    assert not differing, differing
    # what the Plant was given in its first step: our u(t0), read back from the FMU
    for k in ref:
        if k.startswith("Controller.u."):
            assert columns["Plant." + k.split(".", 1)[1]][0] == ref[k][0], k
    for name, comp in system.components.items():  # every start value held, as typed text
        for pname, value in comp.parameters.items():
            assert export_chost.holds(read_back[f"{name}.{pname}"], value), (name, pname)
    assert read_back["Controller.mode"] == ("SMC" if case.startswith("smc") else "FSMC")
    assert read_back["Disturbance.enabled"] == ("true" if "disturbance" in case else "false")


def test_system_mode_names_what_is_wrong_with_a_plan(c_host, tmp_path):
    def run(text):
        (tmp_path / "p.plan").write_text(text)
        return subprocess.run([str(c_host), "--system", str(tmp_path / "p.plan"), "--output-file",
                               str(tmp_path / "o.csv")], env={}, capture_output=True, text=True,
                              timeout=TIMEOUT)
    proc = run("experiment 0 1 0.1\n")
    assert proc.returncode == 1 and "the first directive must be `fmi2host-plan 2`" in proc.stderr
    proc = run("fmi2host-plan 2\nexperiment 0 1 0.1\nget Plant Real q.x\n")
    assert proc.returncode == 1 and "p.plan:3: no fmu Plant before this line" in proc.stderr
    proc = run("fmi2host-plan 1\n")
    assert proc.returncode == 1 and "plan version 1, this host reads 2" in proc.stderr


#: (id, plan text after its first line (the Trajectory FMU, start values, ...), message).
#: Each is a hostile or broken plan that must be refused before anything runs, exit 1.
_FMU_LINE = "fmu Trajectory {fmu}\n"
HOSTILE_PLANS = [
    ("truncated", "experiment 0 1 0.1\n" + _FMU_LINE + "record Trajectory.q_des.x\n",
     "no `end` line: the plan is truncated"),
    ("after end", "experiment 0 1 0.1\n" + _FMU_LINE + "end\nrecord Trajectory.q_des.x\n",
     "record after `end`"),
    ("start is text", "experiment abc 1 0.1\n" + _FMU_LINE + "end\n",
     "experiment START = abc: not a finite number"),
    ("step with garbage", "experiment 0 1 0.1s\n" + _FMU_LINE + "end\n",
     "experiment STEP = 0.1s: not a finite number"),
    ("stop nan", "experiment 0 nan 0.1\n" + _FMU_LINE + "end\n", "STOP = nan: not a finite"),
    ("stop infinite", "experiment 0 1e400 0.1\n" + _FMU_LINE + "end\n",
     "STOP = 1e400: not a finite number"),
    ("step zero", "experiment 0 1 0\n" + _FMU_LINE + "end\n", "need START < STOP and STEP > 0"),
    ("stop before start", "experiment 1 0 0.1\n" + _FMU_LINE + "end\n",
     "need START < STOP and STEP > 0"),
    ("unbounded: tiny step", "experiment 0 1e300 1e-300\n" + _FMU_LINE + "end\n",
     "more than this host's limit"),
    ("unbounded: long run", "experiment 0 1e12 1e-3\n" + _FMU_LINE + "end\n",
     "more than this host's limit"),
    ("extra field", "experiment 0 1 0.1 7\n" + _FMU_LINE + "end\n", "experiment START STOP STEP"),
    ("real start value is text", "experiment 0 1 0.1\n" + _FMU_LINE
     + "start Trajectory Real t0 abc\nend\n", "Trajectory.t0 = abc: not a finite number"),
]


@pytest.mark.parametrize("text, message", [c[1:] for c in HOSTILE_PLANS],
                         ids=[c[0] for c in HOSTILE_PLANS])
def test_hostile_plans_are_refused_before_anything_runs(c_host, libpy, fmu_dir, tmp_path, text,
                                                       message):
    """The pythonfmu Trajectory, run with the recipe for a host without Python (recipe())."""
    plan = tmp_path / "p.plan"
    plan.write_text("fmi2host-plan 2\n" + text.format(fmu=fmu_dir / "Trajectory.fmu"))
    out = tmp_path / "o.csv"
    proc = subprocess.run([str(c_host), "--system", str(plan), "--output-file", str(out)],
                          env=recipe(libpy), capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 1 and message in proc.stderr, (proc.returncode, proc.stderr)
    assert not out.exists() or out.stat().st_size < 100


@pytest.mark.parametrize("args, message", [
    (["--stop-time", "1e12", "--output-interval", "1e-3"], "more than this host's limit"),
    (["--stop-time", "abc"], "--stop-time = abc: not a finite number"),
    (["--instances", "two"], "--instances = two: not an integer"),
    (["--start-value", "enabled", "yes"], "enabled = yes: not a Boolean"),
    (["--start-value", "gain", "1.5x"], "gain = 1.5x: not a finite number"),
], ids=["unbounded", "stop text", "instances text", "boolean yes", "real garbage"])
def test_hostile_command_lines_are_refused(c_host, libpy, fmu_dir, tmp_path, args, message):
    proc = subprocess.run([str(c_host), str(fmu_dir / "Disturbance.fmu"), "--output-file",
                           str(tmp_path / "o.csv"), *args], env=recipe(libpy),
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 1 and message in proc.stderr, (proc.returncode, proc.stderr)
