"""Generate a native FMU's interface from its pythonfmu twin (stdlib + fmpy only).

    python -m native.generate PYTHON_FMU OUT_DIR [--sources-hash HEX] [--xml-starts]

The pythonfmu FMU's ``modelDescription.xml`` is the output of the one Python declaration of the
block (``fmus/<block>/<block>.py``); everything the native FMU declares comes from it, nothing is
kept by hand. Written into OUT_DIR:

* ``modelDescription.xml``: the twin's text with only ``guid`` and ``generationTool`` replaced
  (every variable, unit, ModelStructure, DefaultExperiment, LogCategories and capability flag
  stays byte-identical; ``tests/test_native_interface.py`` diffs the two);
* ``variables.txt``: the variable table the native binary reads at fmi2Instantiate from the
  FMU's ``resources/native/`` (name, value reference, type, causality, variability, start
  value), the log categories and the GUID (which fmi2Instantiate checks against the host's).
  Nothing of it is compiled in: the binaries serve every robot.

Start values: pythonfmu itself writes Real starts with 16 significant digits (``f"{v:.16g}"``),
which does not round-trip (``link1.dh_alpha`` would read 1.570796326794897, the slave holds
pi/2); ``fmus/common/slave.py`` rewrites them with ``repr``, so the XML holds the exact starts.
So that the native FMU starts from the very numbers its twin starts from whatever the XML says,
the generator still instantiates the twin with fmpy, reads every variable's value before
initialization and writes their exact IEEE bits; ``--xml-starts`` uses the XML text
instead (for a machine where the twin cannot run). Where the two differ, the table says so in a
comment ("written ... in the XML"; the tests require that there is none).
"""
from __future__ import annotations

import argparse
import hashlib
import re
import struct
import sys
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

GENERATION_TOOL = "space-robot-fmi native (C++, pinocchio)"
#: Namespace of the native FMUs' GUIDs (uuid5 of the XML text and the sources' hash).
GUID_NAMESPACE = uuid.UUID("3f0b8a4c-2d6e-5f71-8a9b-1c2d3e4f5a6b")
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
#: Format of variables.txt (native/src/fmi/variables.cpp reads it)
FORMAT = 1


def read_xml(fmu: Path) -> str:
    """The modelDescription.xml text of an FMU (a .fmu file or an extracted folder)."""
    if fmu.is_dir():
        return (fmu / "modelDescription.xml").read_text(encoding="utf-8")
    with zipfile.ZipFile(fmu) as z:
        return z.read("modelDescription.xml").decode("utf-8")


def native_xml(text: str, sources_hash: str) -> tuple[str, str]:
    """The native model description (text, GUID): the twin's text with the GUID and the
    generation tool replaced. The GUID is a uuid5 of that text (GUID blanked) and the hash of
    the native sources, so a change of either gives a new GUID and equal inputs the same one."""
    root_tag = re.search(r"<fmiModelDescription\b[^>]*>", text)
    if root_tag is None:
        raise ValueError("no <fmiModelDescription> element")
    head = root_tag.group(0)
    for attribute in ("guid", "generationTool"):
        if not re.search(rf'\s{attribute}="[^"]*"', head):
            raise ValueError(f"<fmiModelDescription> has no {attribute} attribute")
    new_head = re.sub(r'(\sgenerationTool=)"[^"]*"', rf'\1"{GENERATION_TOOL}"', head)
    blank = re.sub(r'(\sguid=)"[^"]*"', r'\1"{}"', new_head)
    blank_text = text.replace(head, blank, 1)
    digest = hashlib.sha256((blank_text + sources_hash).encode()).hexdigest()
    guid = "{%s}" % uuid.uuid5(GUID_NAMESPACE, digest)
    return blank_text.replace(blank, blank.replace('guid="{}"', f'guid="{guid}"'), 1), guid


def variables(text: str) -> list[dict]:
    """The ScalarVariables of a model description, in document order."""
    root = ET.fromstring(text)
    out = []
    for sv in root.find("ModelVariables"):
        kind = next(child for child in sv if child.tag in TYPES)
        out.append({"name": sv.get("name"), "vr": int(sv.get("valueReference")),
                    "type": kind.tag, "causality": sv.get("causality", "local"),
                    "variability": sv.get("variability", "continuous"),
                    "initial": sv.get("initial", ""), "start": kind.get("start")})
    return out


def log_categories(text: str) -> list[str]:
    root = ET.fromstring(text)
    node = root.find("LogCategories")
    return [] if node is None else [c.get("name") for c in node]


def exact_starts(fmu: Path, vs: list[dict]) -> dict[int, object]:
    """The start value of every variable that has one (parameters, inputs), as the twin holds
    it: read in Initialization Mode before anything is set (getters are not allowed earlier)."""
    import shutil
    import tempfile

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu))
    folder = extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix="generate_"))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="generate")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        out: dict[int, object] = {}
        for kind, get in (("Real", slave.getReal), ("Boolean", slave.getBoolean),
                          ("String", slave.getString)):
            vrs = [v["vr"] for v in vs if v["type"] == kind and v["start"] is not None]
            if vrs:
                out.update(zip(vrs, get(vrs)))
        return out
    finally:
        slave.freeInstance()
        shutil.rmtree(folder, ignore_errors=True)


def _bits(value: float) -> str:
    return "%016x" % struct.unpack("<Q", struct.pack("<d", float(value)))[0]


def table(model: str, guid: str, vs: list[dict], categories: list[str],
          exact: dict[int, object] | None) -> str:
    """The variable table of one FMU (resources/native/variables.txt), the format
    native/src/fmi/variables.cpp reads: starts as exact bits, a comment with each Real's repr
    (and the XML's text where the two differ)."""
    lines = [f"native-variables {FORMAT}",
             f"# Generated by native/generate.py from the modelDescription.xml of the pythonfmu "
             f"{model} FMU: do not edit.",
             f"model {model}", f"guid {guid}"]
    lines += [f"log-category {c}" for c in categories]
    for v in vs:
        kind = v["type"]
        if kind not in ("Real", "Integer", "Boolean", "String"):
            raise ValueError(f"{v['name']}: type {kind} is not supported by the native layer")
        if any(ch.isspace() for ch in v["name"][:1] + v["name"][-1:]) or "\n" in v["name"]:
            raise ValueError(f"{v['name']!r}: a variable name may not start or end with a space")
        start = v["start"]
        if exact is not None and v["vr"] in exact:
            value = exact[v["vr"]]
        elif start is None:
            value = None
        else:
            value = {"Real": float, "Integer": int, "Boolean": lambda s: s == "true",
                     "String": str}[kind](start)
        text, note = "-", None
        if kind == "Real" and value is not None:
            value = float(value)
            text = _bits(value if value == value and abs(value) != float("inf") else 0.0)
            note = repr(value)
            if start is not None and float(start) != value:
                note += f", written {start} in the XML"
        elif kind == "Integer" and value is not None:
            text = str(int(value))
        elif kind == "Boolean" and value is not None:
            text = "1" if value else "0"
        elif kind == "String" and value is not None:
            text = "s:" + (value if isinstance(value, str) else value.decode()).encode().hex()
        if note:
            lines.append(f"# {v['name']} = {note}")
        lines.append(f"variable {v['vr']} {kind} {v['causality']} {v['variability']} {text} {v['name']}")
    return "\n".join(lines) + "\n"


def generate(fmu: Path, out: Path, sources_hash: str = "", xml_starts: bool = False) -> dict:
    """Write modelDescription.xml and variables.txt of the native twin of ``fmu`` into ``out``."""
    text = read_xml(fmu)
    model = ET.fromstring(text).find("CoSimulation").get("modelIdentifier")
    xml, guid = native_xml(text, sources_hash)
    vs = variables(text)
    exact = None if xml_starts else exact_starts(fmu, vs)
    out.mkdir(parents=True, exist_ok=True)
    (out / "modelDescription.xml").write_text(xml, encoding="utf-8")
    (out / "variables.txt").write_text(table(model, guid, vs, log_categories(text), exact),
                                       encoding="utf-8")
    return {"model": model, "guid": guid, "variables": len(vs)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmu", type=Path, help="the pythonfmu FMU (.fmu or extracted folder)")
    parser.add_argument("out", type=Path, help="folder for modelDescription.xml, variables.txt")
    parser.add_argument("--sources-hash", default="", help="hash of the native sources (GUID)")
    parser.add_argument("--xml-starts", action="store_true",
                        help="take start values from the XML text, not from the running twin")
    args = parser.parse_args(argv)
    info = generate(args.fmu, args.out, args.sources_hash, args.xml_starts)
    print(f"{info['model']}: {info['variables']} variables, GUID {info['guid']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
