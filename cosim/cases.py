"""The paper's system and its six cases, written as tool-neutral SSP files.

    python -m cosim.cases            # (re)write systems/SpaceRobot/

writes ``SystemStructure.ssd`` (the default variant, ``fsmc-nominal``), one ``<case>.ssd`` variant
per case, and for each case one parameter set per component under ``parameters/<case>/``.
The committed files are what every runner reads (our master, libcosim, the monolithic
reference); a test checks they equal what this script writes, so they cannot drift.

The wiring mirrors the paper's block diagram (Fig. 4): trajectory and plant into the controller,
controller and disturbance into the plant.
"""
from __future__ import annotations

import sys
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, register_namespace, tostring

import numpy as np

from spacerobot import config as cfg
from spacerobot import robot
from spacerobot.disturbance import DisturbanceProfile
from spacerobot.simulation import Scenario

SYSTEM_DIR = Path(__file__).resolve().parent.parent / "systems" / "SpaceRobot"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "https://opensimulationplatform.com/SSP/OSPAnnotations"}
COMPONENTS = ("Trajectory", "Plant", "Controller", "Disturbance")
#: Horizon of every case (s): the 20 s manoeuvre plus 10 s of hold, the window of the
#: steady-state bounds. The paper does not state the horizon of its ITAE; with the fitted
#: deviation the nominal errors are gone (e ~ exp(-0.63 t)) well before 20 s, so the nominal
#: rows barely depend on it, the disturbance rows grow with it (docs/reproduction.md).
STOP_TIME = 30.0
STEP = 1e-3

#: Initial deviation of the plant from the start of the desired trajectory, q0 = Q_START + this
#: (paper order, m and rad). The paper does not give it. Fitted to the FSMC-nominal row of
#: Table 4 only (``python -m cosim.fit``): there each error obeys the same linear ODE, so
#: ITAE_i = K |dev_i| with K = 2.0012 s^2 at 30 s, and dev_i = Table4_i / K_i (4 digits).
#: The sign is not identifiable from that row; we take every deviation positive (the plant
#: starts above the start of the manoeuvre); the other rows change by a few % with the sign
#: (docs/reproduction.md, "Initial deviation").
INITIAL_DEVIATION = np.array([0.02525, 0.07576, 0.05047, 0.02874, 0.02086, 0.0141, 0.02203,
                              0.08809, 0.04406])

CASES = ("fsmc-nominal", "smc-nominal", "fsmc-disturbance", "smc-disturbance",
         "fsmc-parametric", "smc-parametric")
DEFAULT_CASE = "fsmc-nominal"


def connectors() -> dict[str, list[tuple[str, str]]]:
    """Connectors of each component as (name, kind) pairs; all are Real."""
    v = cfg.vector_names
    ch = lambda p: v(p, cfg.CHANNELS)  # noqa: E731
    return {
        "Trajectory": [(n, "output") for n in v("q_des") + v("qd_des") + v("qdd_des")],
        "Plant": [(n, "input") for n in ch("u") + ch("d")]
                 + [(n, "output") for n in v("q") + v("qd")],
        "Controller": [(n, "input") for n in v("q") + v("qd") + v("q_des") + v("qd_des")
                       + v("qdd_des")] + [(n, "output") for n in ch("u") + v("s")],
        "Disturbance": [(n, "output") for n in ch("d")],
    }


def connections() -> list[tuple[str, str, str, str]]:
    """(startElement, startConnector, endElement, endConnector) of the paper's diagram."""
    v = cfg.vector_names
    out = []
    for group in ("q_des", "qd_des", "qdd_des"):
        out += [("Trajectory", n, "Controller", n) for n in v(group)]
    for group in ("q", "qd"):
        out += [("Plant", n, "Controller", n) for n in v(group)]
    out += [("Controller", n, "Plant", n) for n in v("u", cfg.CHANNELS)]
    out += [("Disturbance", d, "Plant", d) for d in v("d", cfg.CHANNELS)]
    return out


def case_parameters(case: str, deviation=INITIAL_DEVIATION) -> dict[str, dict]:
    """Parameter values per component of one case. Every case states the same names, so
    applying any one parameter set fully determines what differs between cases."""
    mode, variant = case.split("-")
    plant_robot = robot.parametric_change() if variant == "parametric" else robot.nominal()
    plant = {k: v for k, v in plant_robot.to_parameters().items()
             if k.startswith(("base.mass", "base.I", "link3.mass", "link3.I"))}
    plant.update(cfg.vector_parameters("q0", cfg.Q_START + np.asarray(deviation)))
    return {
        "Trajectory": cfg.TrajectoryConfig().to_parameters(),
        "Plant": plant,
        "Controller": {"mode": mode.upper()},
        "Disturbance": {"enabled": variant == "disturbance"},
    }


def scenario(case: str, deviation=INITIAL_DEVIATION) -> Scenario:
    """The monolithic twin of one case (``spacerobot.simulation``): each block's FMU defaults
    overridden by the case's parameter sets, exactly as a master applies the .ssv files."""
    params = case_parameters(case, deviation)

    def merged(defaults: dict, block: str) -> dict:
        return {**defaults, **params[block]}

    return Scenario(
        plant=cfg.PlantConfig.from_parameters(merged(cfg.PlantConfig().to_parameters(), "Plant")),
        trajectory=cfg.TrajectoryConfig.from_parameters(
            merged(cfg.TrajectoryConfig().to_parameters(), "Trajectory")),
        controller=cfg.ControllerConfig.from_parameters(
            merged(cfg.ControllerConfig().to_parameters(), "Controller")),
        disturbance=cfg.disturbance_from_parameters(
            merged(cfg.disturbance_parameters(DisturbanceProfile()), "Disturbance")))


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


def system_xml(case: str) -> Element:
    """The SSD of one variant: components, connectors, the case's bindings, connections."""
    root = Element(_q("ssd", "SystemStructureDescription"),
                   {"version": "1.0", "name": f"SpaceRobot {case}"})
    system = SubElement(root, _q("ssd", "System"), {
        "name": "SpaceRobot",
        "description": "Free-flying space robot under SMC/FSMC, Shibabw & Tamiru (Fig. 4)"})
    elements = SubElement(system, _q("ssd", "Elements"))
    for name, conns in connectors().items():
        comp = SubElement(elements, _q("ssd", "Component"),
                          {"name": name, "source": f"resources/{name}.fmu",
                           "type": "application/x-fmu-sharedlibrary"})
        cs = SubElement(comp, _q("ssd", "Connectors"))
        for cname, kind in conns:
            SubElement(SubElement(cs, _q("ssd", "Connector"), {"name": cname, "kind": kind}),
                       _q("ssc", "Real"))
        bindings = SubElement(comp, _q("ssd", "ParameterBindings"))
        SubElement(bindings, _q("ssd", "ParameterBinding"),
                   {"source": f"parameters/{case}/{name}.ssv"})
    links = SubElement(system, _q("ssd", "Connections"))
    for a, ac, b, bc in connections():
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


def render(deviation=INITIAL_DEVIATION) -> dict[str, bytes]:
    """All files of systems/SpaceRobot/, by relative path."""
    files = {"SystemStructure.ssd": _serialize(system_xml(DEFAULT_CASE))}
    for case in CASES:
        files[f"{case}.ssd"] = _serialize(system_xml(case))
        for comp, values in case_parameters(case, deviation).items():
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
