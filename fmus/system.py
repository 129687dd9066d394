"""The paper's system written as tool-neutral SSP files: components, wiring, the six cases.

    python -m fmus.system            # (re)write systems/SpaceRobot/

writes ``SystemStructure.ssd`` (the default variant, ``fsmc-nominal``), one ``<case>.ssd`` variant
per case, and for each case one parameter set per component under ``parameters/<case>/``.
The committed files are what every runner reads (our master, libcosim, the monolithic
reference); a test checks they equal what this script writes, so they cannot drift.

The wiring mirrors the paper's block diagram (Fig. 4): trajectory and plant into the controller,
controller and disturbance into the plant. The case values: ``spacerobot.variants``.
"""
from __future__ import annotations

import sys
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, register_namespace, tostring

from spacerobot import robot as robot_mod
from spacerobot.variants import INITIAL_DEVIATION, STEP, STOP_TIME, variant_parameters, of_robot

SYSTEM_DIR = Path(__file__).resolve().parent.parent / "systems" / "SpaceRobot"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "https://opensimulationplatform.com/SSP/OSPAnnotations"}
COMPONENTS = ("Trajectory", "Plant", "Controller", "Disturbance")


def _names(desc):
    """``v(prefix)`` over the coordinates and ``ch(prefix)`` over the channels of ``desc``."""
    desc = desc or robot_mod.nominal()
    coords = [c.name for c in desc.coordinates()]
    channels = [c.name for c in desc.channels()]
    return (lambda p: [f"{p}.{c}" for c in coords]), (lambda p: [f"{p}.{c}" for c in channels])


def connectors(desc=None) -> dict[str, list[tuple[str, str]]]:
    """Connectors of each component as (name, kind) pairs; all are Real. ``desc``: the robot
    the FMUs are built for (default: the paper's)."""
    v, ch = _names(desc)
    return {
        "Trajectory": [(n, "output") for n in v("q_des") + v("qd_des") + v("qdd_des")],
        "Plant": [(n, "input") for n in ch("u") + ch("d")]
                 + [(n, "output") for n in v("q") + v("qd")],
        "Controller": [(n, "input") for n in v("q") + v("qd") + v("q_des") + v("qd_des")
                       + v("qdd_des")] + [(n, "output") for n in ch("u") + v("s")],
        "Disturbance": [(n, "output") for n in ch("d")],
    }


def connections(desc=None) -> list[tuple[str, str, str, str]]:
    """(startElement, startConnector, endElement, endConnector) of the paper's diagram."""
    v, ch = _names(desc)
    out = []
    for group in ("q_des", "qd_des", "qdd_des"):
        out += [("Trajectory", n, "Controller", n) for n in v(group)]
    for group in ("q", "qd"):
        out += [("Plant", n, "Controller", n) for n in v(group)]
    out += [("Controller", n, "Plant", n) for n in ch("u")]
    out += [("Disturbance", d, "Plant", d) for d in ch("d")]
    return out


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def parameter_set_xml(name: str, values: dict) -> Element:
    """An SSV ParameterSet element."""
    root = Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name})
    params = SubElement(root, _q("ssv", "Parameters"))
    for key, value in values.items():
        p = SubElement(params, _q("ssv", "Parameter"), {"name": key})
        if isinstance(value, bool):
            SubElement(p, _q("ssv", "Boolean"), {"value": str(value).lower()})
        elif isinstance(value, str):
            SubElement(p, _q("ssv", "String"), {"value": value})
        else:
            SubElement(p, _q("ssv", "Real"), {"value": repr(float(value))})
    return root


def system_xml(case: str, desc=None, bound=COMPONENTS) -> Element:
    """The SSD of one variant: components, connectors, the case's bindings (for the
    components in ``bound``), connections."""
    root = Element(_q("ssd", "SystemStructureDescription"),
                   {"version": "1.0", "name": f"SpaceRobot {case}"})
    system = SubElement(root, _q("ssd", "System"), {
        "name": "SpaceRobot",
        "description": "Free-flying space robot under SMC/FSMC, Shibabw & Tamiru (Fig. 4)"})
    elements = SubElement(system, _q("ssd", "Elements"))
    for name, conns in connectors(desc).items():
        comp = SubElement(elements, _q("ssd", "Component"),
                          {"name": name, "source": f"resources/{name}.fmu",
                           "type": "application/x-fmu-sharedlibrary"})
        cs = SubElement(comp, _q("ssd", "Connectors"))
        for cname, kind in conns:
            SubElement(SubElement(cs, _q("ssd", "Connector"), {"name": cname, "kind": kind}),
                       _q("ssc", "Real"))
        if name in bound:
            bindings = SubElement(comp, _q("ssd", "ParameterBindings"))
            SubElement(bindings, _q("ssd", "ParameterBinding"),
                       {"source": f"parameters/{case}/{name}.ssv"})
    links = SubElement(system, _q("ssd", "Connections"))
    for a, ac, b, bc in connections(desc):
        SubElement(links, _q("ssd", "Connection"), {"startElement": a, "startConnector": ac,
                                                    "endElement": b, "endConnector": bc})
    experiment = SubElement(root, _q("ssd", "DefaultExperiment"),
                            {"startTime": "0.0", "stopTime": repr(STOP_TIME)})
    annotations = SubElement(experiment, _q("ssd", "Annotations"))
    annotation = SubElement(annotations, _q("ssc", "Annotation"),
                            {"type": "com.opensimulationplatform"})
    algorithm = SubElement(annotation, _q("osp", "Algorithm"))
    SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(STEP)})
    return root


def _serialize(element: Element) -> bytes:
    for prefix, uri in NS.items():
        register_namespace(prefix, uri)
    indent(element, "  ")
    return tostring(element, encoding="UTF-8", xml_declaration=True) + b"\n"


def render(deviation=INITIAL_DEVIATION, desc=None) -> dict[str, bytes]:
    """All files of the system (systems/SpaceRobot/ for the paper's robot), by relative path.
    The first case is also the default variant SystemStructure.ssd."""
    files = {}
    for case in of_robot(desc):
        params = variant_parameters(case, deviation, desc)
        xml = _serialize(system_xml(case, desc, bound=tuple(params)))
        files.setdefault("SystemStructure.ssd", xml)
        files[f"{case}.ssd"] = xml
        for comp, values in params.items():
            files[f"parameters/{case}/{comp}.ssv"] = _serialize(parameter_set_xml(case, values))
    return files


def write(directory: Path = SYSTEM_DIR) -> list[Path]:
    """Write ``render()`` under ``directory``; return the paths written."""
    written = []
    for rel, data in render().items():
        path = directory / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        written.append(path)
    return written


if __name__ == "__main__":
    for p in write(Path(sys.argv[1]) if len(sys.argv) > 1 else SYSTEM_DIR):
        print(p)
