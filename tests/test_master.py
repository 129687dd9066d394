"""The system: the master's closed loop against the monolithic loop, recording, CLI, checks."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cosim
from fmus import system
from spacerobot import variants
from cosim.__main__ import main as cli
from cosim import CoSimulation
from cosim.recorder import CsvRecorder, read_csv
from cosim.ssd import SystemDescriptionError, read_system_description
from spacerobot import config as cfg
from spacerobot.simulation import simulate

pytestmark = pytest.mark.fmu
ROOT = Path(__file__).resolve().parent.parent


def stack(result: dict, component: str, group: str, names=cfg.COORDINATES) -> np.ndarray:
    return np.column_stack([result[f"{component}.{group}.{n}"] for n in names])


@pytest.mark.parametrize("case", ["fsmc-nominal", "smc-disturbance", "fsmc-parametric"])
def test_master_equals_monolithic_loop(ssp, case):
    # Same equations, same ordering, same step: both evaluate identical float operations in
    # the same order, so the same bits are required (measured difference: exactly 0.0).
    stop = 2.0
    co = cosim.simulate(ssp, variant=case, stop=stop)
    ref = simulate(variants.closed_loop(case), stop=stop, step=1e-3)
    np.testing.assert_array_equal(co["time"], ref["time"])
    for comp, group, key, names in (("Plant", "q", "q", cfg.COORDINATES),
                                    ("Plant", "qd", "qd", cfg.COORDINATES),
                                    ("Controller", "u", "u", cfg.CHANNELS),
                                    ("Controller", "s", "s", cfg.COORDINATES),
                                    ("Plant", "ee", "ee", ("x", "y", "z"))):
        np.testing.assert_array_equal(stack(co, comp, group, names), ref[key],
                                      err_msg=f"{comp}.{group}")


def test_feedthrough_orders_the_controller_last(ssp):
    sim = CoSimulation(read_system_description(ssp))
    order = sim.order
    assert order.index("Controller") > max(order.index("Plant"), order.index("Trajectory"))


def test_csv_recording_with_units_and_status(ssp, tmp_path):
    rec = CsvRecorder(tmp_path / "run.csv")
    CoSimulation(read_system_description(ssp), record=["Plant.q.th1", "Controller.u.tau1"]).run(
        stop=0.1, recorder=rec)
    header = (tmp_path / "run.csv").read_text().splitlines()[0]
    assert header == "time [s],Plant.q.th1 [rad],Controller.u.tau1 [N.m]"
    data = read_csv(tmp_path / "run.csv")
    assert len(data["time"]) == 101 and data["time"][-1] == pytest.approx(0.1, abs=1e-15)
    status = json.loads((tmp_path / "run.json").read_text())
    assert status["complete"] and status["rows"] == 101
    assert not (tmp_path / "run.csv.partial").exists()


def test_cli_runs_a_variant_and_the_study_plots_it(ssp, tmp_path):
    from study import figures
    assert cli(["run", str(ssp), "--variant", "smc-nominal", "--stop", "0.05",
                "--out", str(tmp_path)]) == 0
    csv = tmp_path / "smc-nominal.csv"
    assert figures.main([str(csv)]) == 0
    assert (tmp_path / "smc-nominal.png").stat().st_size > 10_000
    # the file holds the run, not just a file: the monolithic twin's values, to the digits the
    # CSV keeps (repr round trip: exactly)
    data = read_csv(csv)
    ref = simulate(variants.closed_loop("smc-nominal"), stop=0.05, step=1e-3)
    np.testing.assert_array_equal(data["time"], ref["time"])
    for i, c in enumerate(cfg.COORDINATES):
        np.testing.assert_array_equal(data[f"Plant.q.{c}"], ref["q"][:, i], err_msg=c)


@pytest.mark.parametrize("args, message", [
    (["--step", "0"], "step = 0.0: must be > 0 s"),
    (["--stop", "-1"], "stop = -1.0: must be > start"),
    (["--variant", "nope"], "no variant nope.ssd"),
])
def test_cli_rejects_bad_arguments(ssp, tmp_path, capsys, args, message):
    assert cli(["run", str(ssp), "--out", str(tmp_path)] + args) == 2
    assert message in capsys.readouterr().err


def _edited_system(fmu_dir, tmp_path, edit) -> Path:
    folder = tmp_path / "system"
    shutil.copytree(system.SYSTEM_DIR, folder)
    resources = folder / "resources"
    resources.mkdir()
    for name in system.COMPONENTS:
        shutil.copy(fmu_dir / f"{name}.fmu", resources)
    ssd = folder / "SystemStructure.ssd"
    ssd.write_text(edit(ssd.read_text()))
    return folder


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace("resources/Plant.fmu", "resources/Missing.fmu"),
     "component Plant: FMU 'resources/Missing.fmu' not found"),
    (lambda s: s.replace('endConnector="q.x"', 'endConnector="q.nope"', 1),
     "Controller has no connector 'q.nope'"),
    (lambda s: s.replace('endConnector="q.y"', 'endConnector="q.x"', 1),
     "input Controller.q.x has two sources"),
    (lambda s: s.replace('startElement="Plant" startConnector="qd.x"',
                         'startElement="Controller" startConnector="s.x"'),
     "algebraic loop: direct feedthrough around Controller -> Controller"),
    (lambda s: s.replace('startElement="Plant" startConnector="q.x"',
                         'startElement="Controller" startConnector="u.force_x"'),
     r"connection Controller.u.force_x -> Controller.q.x: units differ, 'N' -> 'm'"),
])
def test_inconsistent_systems_are_refused_before_running(fmu_dir, tmp_path, edit, message):
    folder = _edited_system(fmu_dir, tmp_path, edit)
    with pytest.raises(SystemDescriptionError, match=message):
        CoSimulation(read_system_description(folder))


def test_unknown_parameter_is_refused(fmu_dir, tmp_path):
    folder = _edited_system(fmu_dir, tmp_path, lambda s: s)
    ssv = folder / "parameters" / "fsmc-nominal" / "Controller.ssv"
    ssv.write_text(ssv.read_text().replace('name="mode"', 'name="modus"'))
    with pytest.raises(SystemDescriptionError, match="Controller: parameter set names 'modus'"):
        CoSimulation(read_system_description(folder))


def test_committed_system_files_equal_the_case_table():
    rendered = system.render()
    on_disk = {p.relative_to(system.SYSTEM_DIR).as_posix(): p.read_bytes()
               for p in system.SYSTEM_DIR.rglob("*") if p.is_file()}
    assert on_disk == rendered, "run `python -m fmus.system` and commit systems/"


def _diverging_system(fmu_dir, tmp_path) -> Path:
    """The nominal system with a 1e300 N m disturbance on joint 1: the plant blows up."""
    folder = _edited_system(fmu_dir, tmp_path, lambda s: s)
    ssv = folder / "parameters" / "fsmc-nominal" / "Disturbance.ssv"
    text = ssv.read_text().replace('value="false"', 'value="true"')
    extra = ('<ssv:Parameter name="amplitude.tau1"><ssv:Real value="1e300" /></ssv:Parameter>'
             "</ssv:Parameters>")
    ssv.write_text(text.replace("</ssv:Parameters>", extra))
    return folder


def test_failure_mid_run_keeps_the_rows_and_says_why(fmu_dir, tmp_path, capsys):
    folder = _diverging_system(fmu_dir, tmp_path)
    out = tmp_path / "out"
    assert cli(["run", str(folder), "--stop", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "simulation failed: Plant: fmi2DoStep at t = " in err and "not finite" in err
    status = json.loads((out / "SystemStructure.json").read_text())
    assert status["complete"] is False and status["failed_component"] == "Plant"
    data = read_csv(out / "SystemStructure.csv")
    assert len(data["time"]) == status["rows"] >= 2
    assert data["time"][-1] == pytest.approx(status["time"], abs=1e-12)
    assert np.isfinite(data["Plant.q.th1"]).all()


def test_a_killed_run_leaves_no_file_under_the_final_name(ssp, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(ssp), "--stop", "30",
                             "--out", str(out)], cwd=ROOT)
    partial = out / "SystemStructure.csv.partial"
    for _ in range(600):
        if partial.exists() and partial.stat().st_size > 100_000:
            break
        subprocess.run(["sleep", "0.05"])
    proc.kill()
    proc.wait()
    assert partial.exists() and not (out / "SystemStructure.csv").exists()


def test_parameter_overrides_reach_the_fmus(ssp):
    from cosim.ssd import with_parameters
    base = read_system_description(ssp)
    changed = with_parameters(base, {"Controller.mode": "SMC", "Plant.q0.x": 0.5})
    assert base.components["Plant"].parameters["q0.x"] != 0.5
    r = CoSimulation(changed, record=["Plant.q.x"]).run(stop=0.01, recorder=cosim.MemoryRecorder())
    assert r.result()["Plant.q.x"][0] == 0.5
    with pytest.raises(SystemDescriptionError, match="no component 'Nope'"):
        with_parameters(base, {"Nope.x": 1.0})


def test_runs_leave_no_extraction_folders(ssp, tmp_path, monkeypatch):
    # a temporary folder of its own: other jobs on the machine extract FMUs into /tmp too
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    for _ in range(2):
        CoSimulation(read_system_description(ssp)).run(stop=0.01)
        assert list(tmp_path.glob("fmu_*")) == []  # (the .ssp stays extracted until exit)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_process_that_ran_the_fmus_exits_cleanly(ssp, algorithm):
    # pythonfmu's binary frees its interpreter state twice at process exit (a use-after-free
    # that valgrind shows in finalizePythonInterpreter); the master releases that state when it
    # frees each FMU (cosim.fmu._release_pythonfmu_state). Without it this child aborted at exit
    # ("free(): corrupted unsorted chunks", status -6) whenever the heap layout exposed it.
    code = (f"import cosim; r = cosim.simulate({str(ssp)!r}, stop=0.01, "
            f"algorithm={algorithm!r}); print(len(r['time']))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "11\n", "")
