"""The native layer is sized by the model description, not by a literal 3.

A Plant model description with n arm joints is made from the 3-joint one (link3.*, *.th3 and
*.tau3 cloned or dropped, value references renumbered), the generator writes its table, and the
Plant sources are compiled against the static libraries of ``make native`` (no second pinocchio
compile). The FMU then runs against the Python core built for the same n (spacerobot.dynamics and
spacerobot.integrator, which are sized by the description): the same bits.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from native_helpers import ROOT, model_description, native_dir  # noqa: F401

sys.path.insert(0, str(ROOT / "native"))
import generate  # noqa: E402

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
SRC = ROOT / "native" / "src"


def resize(xml: str, n: int) -> str:
    """The 3-joint Plant description with n joints (clones of joint 3, or joints dropped)."""
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables")
    rows = []
    for sv in list(variables):
        name = sv.get("name")
        m = re.match(r"^(link)(\d+)(\..*)$", name) or re.match(r"^(.*\.(?:th|tau))(\d+)()$", name)
        if m is None:
            rows.append(sv)
            continue
        if int(m.group(2)) <= min(n, 3):
            rows.append(sv)
        if int(m.group(2)) == 3:
            for i in range(4, n + 1):
                clone = ET.fromstring(ET.tostring(sv))
                clone.set("name", f"{m.group(1)}{i}{m.group(3)}")
                rows.append(clone)
    for sv in list(variables):
        variables.remove(sv)
    for k, sv in enumerate(rows):
        sv.set("valueReference", str(k))
        variables.append(sv)
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    for tag in ("Outputs", "InitialUnknowns"):
        node = ET.SubElement(structure, tag)
        for k, sv in enumerate(rows, start=1):
            if sv.get("causality") == "output":
                ET.SubElement(node, "Unknown", {"index": str(k), "dependencies": ""})
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


def build_plant(native_dir: Path, n: int, tmp: Path) -> Path:  # noqa: F811
    xml = resize(model_description(native_dir / "Plant.fmu"), n)
    gen = tmp / "gen"
    gen.mkdir()
    (gen / "modelDescription.xml").write_text(xml)
    vs = generate.variables(xml)
    assert generate.joints(vs) == n
    guid = ET.fromstring(xml).get("guid")
    (gen / "model_variables.hpp").write_text(generate.header("Plant", guid, vs, n, [], None))
    libs = native_dir / "cmake"
    so = tmp / "Plant.so"
    cxx = shutil.which("c++") or shutil.which("g++")
    subprocess.run([cxx, "-std=c++17", "-O2", "-DNDEBUG", "-ffp-contract=off", "-fPIC", "-shared",
                    "-fvisibility=hidden", f"-I{SRC}", f"-I{ROOT / 'native' / 'include'}",
                    f"-I{gen}", str(SRC / "models" / "plant.cpp"),
                    str(SRC / "fmi" / "model_info.cpp"), str(SRC / "fmi" / "instance.cpp"),
                    str(SRC / "fmi" / "fmi2_functions.cpp"), str(libs / "libnative_core.a"),
                    str(libs / "libnative_dynamics.a"), "-static-libstdc++", "-static-libgcc",
                    f"-Wl,--version-script={SRC / 'fmi' / 'exports.map'}", "-o", str(so)],
                   check=True)
    fmu = tmp / "Plant.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", xml)
        z.write(so, "binaries/linux64/Plant.so")
    return fmu


@pytest.mark.parametrize("n", [1, 3, 6])
def test_plant_with_n_joints_matches_the_python_core(native_dir, tmp_path, n):  # noqa: F811
    # Driven call by call (fmpy's simulate_fmu interpolates even a constant input, which can
    # move it by a rounding unit).
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from spacerobot import robot
    from spacerobot.dynamics import RobotDynamics
    from spacerobot.integrator import integrate, plant_rhs

    fmu = build_plant(native_dir, n, tmp_path)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    starts = {v.name: float(v.start) for v in md.modelVariables
              if v.causality == "parameter" and v.type == "Real"}
    coords = ["x", "y", "z", "phi", "theta", "psi"] + [f"th{i}" for i in range(1, n + 1)]
    channels = ["force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z"] + \
        [f"tau{i}" for i in range(1, n + 1)]
    u = np.array([{"force_x": 2.0, "torque_y": 0.5, "tau1": -0.2, f"tau{n}": 0.3}.get(c, 0.0)
                  for c in channels])
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp_path / "x")),
                      modelIdentifier="Plant", instanceName="plant")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.setReal([vr[f"u.{c}"] for c in channels], list(u))
    out = [vr[f"q.{c}"] for c in coords] + [vr[f"qd.{c}"] for c in coords]

    desc = robot.RobotDescription.from_parameters(starts, n_joints=n)
    dyn = RobotDynamics(desc)
    x = np.array([starts[f"q0.{c}"] for c in coords] + [starts[f"qd0.{c}"] for c in coords])
    h = 1e-2
    for k in range(20):
        slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        x = integrate(plant_rhs, k * h, x, u, h, starts["max_step"], dyn)
        np.testing.assert_array_equal(np.array(slave.getReal(out)), x, err_msg=f"step {k}")
    assert x[6] != starts["q0.th1"]  # it moved
    slave.terminate()
    slave.freeInstance()
