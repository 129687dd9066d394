"""Each FMU as an FMU: built into a temporary folder, validated, run alone with fmpy."""
from __future__ import annotations

import hashlib
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from fmus import build as build_fmus
from fmu_helpers import Fmu
from spacerobot.config import CHANNELS, COORDINATES, Q_END, Q_START

pytestmark = pytest.mark.fmu
NAMES = list(build_fmus.FMUS)


def fmu(fmu_dir, name) -> str:
    return str(fmu_dir / f"{name}.fmu")


@pytest.mark.parametrize("name", NAMES)
def test_validates_with_zero_problems(fmu_dir, name):
    assert validate_fmu(fmu(fmu_dir, name)) == []


@pytest.mark.parametrize("name", NAMES)
def test_every_variable_has_description_unit_and_start(fmu_dir, name):
    with zipfile.ZipFile(fmu(fmu_dir, name)) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert root.find("UnitDefinitions") is not None
    assert root.find("DefaultExperiment").get("stepSize") == "0.001"
    assert "generationDateAndTime" not in root.attrib
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    for var in root.find("ModelVariables"):
        assert var.get("description"), var.get("name")
        real = var.find("Real")
        if real is not None:
            assert real.get("unit") in units, var.get("name")
        if var.get("causality") in ("parameter", "input"):
            assert list(var)[0].get("start") is not None, var.get("name")


@pytest.mark.parametrize("name", NAMES)
def test_real_start_values_in_the_xml_are_the_values_the_fmu_starts_with(fmu_dir, name,
                                                                         tmp_path):
    # pythonfmu writes a Real start with 16 significant digits, which reads back as another
    # double when the value needs 17; a tool that takes the XML's start values (and the
    # native twins, generated from this XML) would then start elsewhere. Exact equality.
    f = Fmu(fmu_dir, name, tmp_path)
    reals = [v for v in f.md.modelVariables if v.type == "Real" and v.start is not None]
    slave = f.instance()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        values = slave.getReal([v.valueReference for v in reals])
    finally:
        slave.freeInstance()
    assert [(v.name, v.start) for v, x in zip(reals, values) if float(v.start) != x] == []


def test_model_structure_declares_the_real_feedthrough(fmu_dir):
    md = {n: read_model_description(fmu(fmu_dir, n)) for n in ("Plant", "Controller")}
    controller_inputs = {v.name for v in md["Controller"].modelVariables if v.causality == "input"}
    for unknown in md["Controller"].outputs:
        deps = {d.name for d in unknown.dependencies}
        if unknown.variable.name.startswith("u."):  # u uses every input, s not qdd_des
            assert deps == controller_inputs
        else:
            assert deps == {n for n in controller_inputs if not n.startswith("qdd_des.")}
    for unknown in md["Plant"].outputs:
        assert unknown.dependencies == []
    plant_inputs = {v.name for v in md["Plant"].modelVariables if v.causality == "input"}
    for unknown in md["Plant"].initialUnknowns:
        assert not {d.name for d in unknown.dependencies} & plant_inputs


def test_build_is_reproducible(tmp_path, fmu_dir):
    again = build_fmus.build_fmu("Controller", tmp_path)
    digest = lambda p: hashlib.sha256(Path(p).read_bytes()).hexdigest()  # noqa: E731
    assert digest(again) == digest(fmu(fmu_dir, "Controller"))


def test_trajectory_alone(fmu_dir):
    r = simulate_fmu(fmu(fmu_dir, "Trajectory"), stop_time=25.0, output_interval=0.5)
    t = r["time"]
    mid, end = np.flatnonzero(t == 10.0)[0], -1
    for i, c in enumerate(COORDINATES):
        assert r[f"q_des.{c}"][0] == Q_START[i]
        assert r[f"q_des.{c}"][mid] == pytest.approx((Q_START[i] + Q_END[i]) / 2, abs=1e-15)
        assert r[f"q_des.{c}"][end] == Q_END[i] and r[f"qd_des.{c}"][end] == 0


def test_disturbance_alone(fmu_dir):
    # Against Section 5's sinusoids as printed, with Eq. 19's sign (verification/references.py),
    # not against the DisturbanceProfile the FMU wraps. 1e-15: the same sines (measured 5.6e-17).
    from verification.references import paper_disturbance
    r = simulate_fmu(fmu(fmu_dir, "Disturbance"), stop_time=5.0, output_interval=0.25)
    for k in range(len(r)):
        expected = paper_disturbance(r["time"][k])
        got = np.array([r[f"d.{c}"][k] for c in CHANNELS])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    off = simulate_fmu(fmu(fmu_dir, "Disturbance"), stop_time=1.0, start_values={"enabled": False})
    assert all(not off[f"d.{c}"].any() for c in CHANNELS)


@pytest.mark.parametrize("mode, switching", [("FSMC", 0.3), ("SMC", 1.0)])
def test_controller_alone(fmu_dir, mode, switching):
    # Same hand computation as tests/test_control.py: 128 kg x (0.15 + 0.6 + 0.1 f(0.3)).
    r = simulate_fmu(fmu(fmu_dir, "Controller"), stop_time=1e-3, output_interval=1e-3,
                     start_values={"q_des.x": 0.1, "mode": mode})
    assert r["u.force_x"][0] == pytest.approx(128 * (0.75 + 0.1 * switching), rel=1e-13)
    assert r["s.x"][0] == pytest.approx(0.3, rel=1e-15)


def test_plant_alone_momentum_is_impulse(fmu_dir):
    # A constant 128 N thrust on the 128 kg robot for 1 s, from rest: linear momentum grows by
    # exactly F t = 128 N s (RK4 integrates a constant force exactly; 1e-9 relative leaves room
    # for rounding over 1000 steps), and the kinetic energy equals the work F (x(1) - x(0)) of
    # the force on its point of application, the base CoM (to RK4's accuracy, ~1e-12 here).
    # The thrust does not pass through the system CoM, so the arm swings: T != p^2 / 2m.
    signal = np.array([(0.0, 128.0), (1.0, 128.0)], dtype=[("time", float), ("u.force_x", float)])
    r = simulate_fmu(fmu(fmu_dir, "Plant"), stop_time=1.0, output_interval=1e-3, input=signal,
                     start_values={f"q0.{c}": 0.0 for c in COORDINATES})
    assert r["momentum.x"][-1] == pytest.approx(128.0, rel=1e-9)
    work = 128.0 * (r["q.x"][-1] - r["q.x"][0])
    assert r["kinetic_energy"][-1] == pytest.approx(work, rel=1e-9)
    assert r["kinetic_energy"][-1] > 128.0**2 / (2 * 128.0)


# get/set/serialize FMU state to the same bits: tests/test_native_fmus.py, on both builds.


def test_fmus_in_one_process_use_their_own_core_copies(fmu_dir, tmp_path):
    slaves = []
    for name in ("Plant", "Controller"):
        f = Fmu(fmu_dir, name, tmp_path)
        slaves.append(f.instance())
        f.initialize(slaves[-1])
    cores = {m: mod for m, mod in sys.modules.items()
             if m.startswith("spacerobot_") and m.count(".") == 0}
    owners = {m.split("_")[1] for m in cores}
    assert {"plant", "controller"} <= owners
    for name, module in cores.items():
        # each copy lives inside the resources folder of its own FMU
        assert Path(module.__file__).parent.name == name
    Fmu.close(*slaves)


def _in_initialization_mode(f: Fmu, inputs: dict, output: str) -> tuple[float, float]:
    """Set ``inputs`` in Initialization Mode; read ``output`` there and after leaving it."""
    slave = f.instance("init")
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    f.set(slave, inputs)
    during = slave.getReal([f.vr[output]])[0]
    slave.exitInitializationMode()
    after = slave.getReal([f.vr[output]])[0]
    Fmu.close(slave)
    return during, after


def test_outputs_are_computed_in_initialization_mode(fmu_dir, tmp_path):
    # InitialUnknowns declares the outputs computable from the parameters (and the inputs, for
    # the Controller) in Initialization Mode; a host such as libcosim reads them there.
    plant = Fmu(fmu_dir, "Plant", tmp_path)
    assert _in_initialization_mode(plant, {"q0.x": 0.5}, "q.x") == (0.5, 0.5)
    during, after = _in_initialization_mode(Fmu(fmu_dir, "Controller", tmp_path),
                                            {"q_des.x": 0.1}, "u.force_x")
    assert during == after == pytest.approx(128 * 0.78, rel=1e-13)
