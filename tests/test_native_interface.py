"""The native FMUs declare exactly their pythonfmu twins' interface (one Python declaration).

native/generate.py writes each native modelDescription.xml from the twin's; only the GUID and
generationTool may differ (the capability flags are the same: both FMUs can do the same).
The native SSP is the pythonfmu SSP with the FMU files replaced (same entry names).
"""
from __future__ import annotations

import zipfile
from xml.etree import ElementTree as ET

import pytest

from native_helpers import MODELS, ROOT, model_description, native_dir, without_identity  # noqa: F401

from native import generate

pytestmark = pytest.mark.fmu


@pytest.mark.parametrize("model", MODELS)
def test_model_description_is_the_twins_but_guid_and_tool(fmu_dir, native_dir, model):  # noqa: F811
    python = model_description(fmu_dir / f"{model}.fmu")
    native = model_description(native_dir / f"{model}.fmu")
    assert without_identity(native) == without_identity(python)  # byte for byte otherwise
    p, n = ET.fromstring(python), ET.fromstring(native)
    assert n.get("guid") != p.get("guid")
    assert n.get("generationTool") == generate.GENERATION_TOOL
    assert n.find("CoSimulation").attrib == p.find("CoSimulation").attrib


@pytest.mark.parametrize("model", MODELS)
def test_generated_table_has_every_variable_with_the_twins_start_values(fmu_dir, native_dir, model):  # noqa: F811
    from fmpy import read_model_description
    with zipfile.ZipFile(native_dir / f"{model}.fmu") as z:
        table = z.read("resources/native/variables.txt").decode()
    md = read_model_description(str(native_dir / f"{model}.fmu"))
    assert f"\nguid {md.guid}\n" in table
    rows = [line.split(" ", 6) for line in table.splitlines() if line.startswith("variable ")]
    assert [(int(r[1]), r[2], r[6]) for r in rows] == \
        [(v.valueReference, v.type, v.name) for v in md.modelVariables]
    # the table holds the twin's exact numbers (pi/2 as its IEEE bits), and the XML the same
    # ones: the generator notes "written ... in the XML" where they differ (pythonfmu's own 16
    # digits wrote 1.570796326794897; fmus/common/slave.py writes repr)
    if model == "Plant":
        assert "# link1.dh_alpha = 1.5707963267948966\n" \
            "variable " in table and " 3ff921fb54442d18 link1.dh_alpha\n" in table
    assert "in the XML" not in table


def test_native_ssp_differs_only_in_the_fmu_files(fmu_dir, native_dir):  # noqa: F811
    with zipfile.ZipFile(fmu_dir / "SpaceRobot.ssp") as p, \
            zipfile.ZipFile(native_dir / "SpaceRobot.ssp") as n:
        assert sorted(p.namelist()) == sorted(n.namelist())
        for name in p.namelist():
            if name.endswith(".fmu"):
                assert n.read(name) == (native_dir / name.split("/")[-1]).read_bytes()
                assert n.read(name) != p.read(name)
            else:
                assert n.read(name) == p.read(name), name


@pytest.mark.parametrize("model", MODELS)
def test_fmu_carries_its_sources(native_dir, model):  # noqa: F811
    with zipfile.ZipFile(native_dir / f"{model}.fmu") as z:
        names = set(z.namelist())
    assert {"sources/CMakeLists.txt", "resources/native/variables.txt", "resources/native/robot.txt",
            "sources/src/fmi/fmi2_functions.cpp", f"sources/src/models/{model.lower()}.cpp",
            "sources/include/fmi2/fmi2Functions.h", f"binaries/linux64/{model}.so"} <= names


def _synthetic(n: int) -> str:
    """A model description with n joints (names only matter to the generator)."""
    coords = ["x", "y", "z", "phi", "theta", "psi"] + [f"th{i}" for i in range(1, n + 1)]
    names = [f"link{i}.mass" for i in range(1, n + 1)] + [f"q.{c}" for c in coords] \
        + [f"d.tau{i}" for i in range(1, n + 1)]
    rows = "".join(f'<ScalarVariable name="{name}" valueReference="{k}" causality="output" '
                   f'variability="continuous"><Real start="0.5"/></ScalarVariable>'
                   for k, name in enumerate(names))
    return (f'<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{{x}}" '
            f'generationTool="t"><CoSimulation modelIdentifier="M"/>'
            f'<ModelVariables>{rows}</ModelVariables></fmiModelDescription>')


@pytest.mark.parametrize("n", [1, 3, 6])
def test_generator_writes_every_variable_whatever_the_robot(n):
    text = _synthetic(n)
    vs = generate.variables(text)
    table = generate.table("M", "{g}", vs, [], None)
    assert f"variable {len(vs) - 1} Real output continuous 3fe0000000000000 d.tau{n}\n" in table
    assert table.startswith(f"native-variables {generate.FORMAT}\n") and "guid {g}\n" in table
    xml, guid = generate.native_xml(text, "h")
    assert guid in xml and generate.GENERATION_TOOL in xml
