"""Reading an SSP system description (SSP 1.0 ``.ssd`` with ``.ssv`` parameter sets).

``read_system_description(path, variant)`` takes an ``.ssp`` archive, a folder holding
``SystemStructure.ssd``, or an ``.ssd`` file, and returns typed, immutable dataclasses named as
in the standard. Problems found in the files (missing FMU or parameter file, a connection to an
unknown component or connector, an input with two sources) are collected and raised together in
one ``SystemDescriptionError``, one line per problem naming the element. Checks that need the
FMUs' model descriptions live in ``cosim.algorithm``.
"""
from __future__ import annotations

import atexit
import dataclasses
import functools
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
OSP = "{https://opensimulationplatform.com/SSP/OSPAnnotations}"
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


class ProblemsError(ValueError):
    """One or more problems found in an input file; ``problems`` lists them, one line each."""

    heading = "invalid input"

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__(f"{self.heading}:\n  " + "\n  ".join(self.problems))


class SystemDescriptionError(ProblemsError):
    """Problems in a system description (SSD, SSV, or against the FMUs)."""

    heading = "invalid system description"


@dataclass(frozen=True)
class Connector:
    """A component's port: name (the FMU variable), kind (input/output/parameter), type."""

    name: str
    kind: str
    type: str


@dataclass(frozen=True)
class Component:
    """An FMU instance: name, absolute path of its FMU, connectors, bound parameter values."""

    name: str
    source: Path
    connectors: tuple[Connector, ...]
    parameters: dict = field(default_factory=dict)

    def connector(self, name: str) -> Connector | None:
        """The connector called ``name``, or None."""
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class Connection:
    """Output ``start_element.start_connector`` feeds input ``end_element.end_connector``."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self) -> str:
        return (f"{self.start_element}.{self.start_connector} -> "
                f"{self.end_element}.{self.end_connector}")


@dataclass(frozen=True)
class DefaultExperiment:
    """Start and stop time (s) and the fixed communication step (s) if the SSD gives one."""

    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None


@dataclass(frozen=True)
class SystemDescription:
    """A whole system: components by name (in file order), connections, default experiment."""

    name: str
    components: dict[str, Component]
    connections: tuple[Connection, ...]
    experiment: DefaultExperiment
    path: Path


def _extract(ssp: Path) -> Path:
    """Extract an .ssp once per process and content (path, size, mtime); removed at exit."""
    stat = ssp.stat()
    return _extract_cached(ssp.resolve(), stat.st_size, stat.st_mtime_ns)


@functools.lru_cache(maxsize=16)
def _extract_cached(ssp: Path, size: int, mtime_ns: int) -> Path:
    folder = Path(tempfile.mkdtemp(prefix="ssp_"))
    atexit.register(shutil.rmtree, folder, True)
    with zipfile.ZipFile(ssp) as z:
        z.extractall(folder)
    return folder


def locate_ssd(path: Path | str, variant: str | None = None) -> Path:
    """Path of the ``.ssd`` to read: ``variant.ssd`` (default ``SystemStructure.ssd``) inside an
    ``.ssp`` (extracted to a temporary folder) or a folder, or ``path`` itself if an ``.ssd``."""
    path = Path(path)
    if not path.exists():
        raise SystemDescriptionError([f"system description {path} does not exist"])
    if path.suffix == ".ssd":
        return path
    folder = _extract(path) if path.suffix == ".ssp" else path
    ssd = folder / f"{variant or 'SystemStructure'}.ssd"
    if not ssd.is_file():
        found = sorted(p.stem for p in folder.glob("*.ssd"))
        raise SystemDescriptionError([f"{path}: no variant {ssd.name}; it has {found}"])
    return ssd


def parameter_values(parameter_set: ET.Element) -> dict:
    """Values of an ssv:ParameterSet element by parameter name (float, int, bool or str)."""
    convert = {"Real": float, "Integer": int, "String": str,
               "Boolean": lambda v: v.strip().lower() in ("true", "1")}
    values = {}
    for p in parameter_set.iter(f"{SSV}Parameter"):
        (typed,) = list(p)
        values[p.get("name")] = convert[typed.tag.removeprefix(SSV)](typed.get("value"))
    return values


def read_parameter_set(path: Path) -> dict:
    """Values of an ``.ssv`` file by parameter name."""
    return parameter_values(ET.parse(path).getroot())


def _component(node, base: Path, problems: list[str]) -> Component:
    name = node.get("name")
    source = (base / node.get("source", "")).resolve()
    if not source.is_file():
        problems.append(f"component {name}: FMU {node.get('source')!r} not found ({source})")
    connectors = []
    for c in node.iter(f"{SSD}Connector"):
        kinds = [child.tag.removeprefix(SSC) for child in c if child.tag.startswith(SSC)]
        connectors.append(Connector(c.get("name"), c.get("kind"), kinds[0] if kinds else "Real"))
    parameters: dict = {}
    for binding in node.iter(f"{SSD}ParameterBinding"):
        ssv = binding.get("source")
        if ssv is None:
            inline = binding.find(f"{SSD}ParameterValues/{SSV}ParameterSet")
            if inline is not None:
                parameters.update(parameter_values(inline))
            continue
        ssv_path = base / ssv
        if not ssv_path.is_file():
            problems.append(f"component {name}: parameter set {ssv!r} not found")
            continue
        parameters.update(read_parameter_set(ssv_path))
    return Component(name, source, tuple(connectors), parameters)


def _experiment(root) -> DefaultExperiment:
    node = root.find(f"{SSD}DefaultExperiment")
    if node is None:
        return DefaultExperiment()
    step = node.find(f".//{OSP}FixedStepAlgorithm")
    stop = node.get("stopTime")
    return DefaultExperiment(float(node.get("startTime", 0.0)),
                             None if stop is None else float(stop),
                             None if step is None else float(step.get("baseStepSize")))


def read_system_description(path: Path | str, variant: str | None = None) -> SystemDescription:
    """Read and check a system description; raise SystemDescriptionError listing all problems."""
    ssd = locate_ssd(path, variant)
    try:
        root = ET.parse(ssd).getroot()
    except ET.ParseError as exc:
        raise SystemDescriptionError([f"{ssd}: not well-formed XML: {exc}"]) from None
    problems: list[str] = []
    system = root.find(f"{SSD}System")
    if system is None:
        raise SystemDescriptionError([f"{ssd}: no ssd:System element"])
    components = {}
    for node in system.iter(f"{SSD}Component"):
        comp = _component(node, ssd.parent, problems)
        if comp.name in components:
            problems.append(f"component {comp.name}: defined twice")
        components[comp.name] = comp
    connections = tuple(
        Connection(c.get("startElement"), c.get("startConnector"),
                   c.get("endElement"), c.get("endConnector"))
        for c in system.iter(f"{SSD}Connection"))
    problems += _check_connections(components, connections)
    if problems:
        raise SystemDescriptionError(problems)
    return SystemDescription(system.get("name") or root.get("name"), components, connections,
                             _experiment(root), ssd)


def _check_connections(components: dict, connections) -> list[str]:
    problems = []
    sources: dict[tuple, Connection] = {}
    for c in connections:
        for role, elem, conn, kinds in (("start", c.start_element, c.start_connector,
                                         ("output", "parameter", "calculatedParameter")),
                                        ("end", c.end_element, c.end_connector,
                                         ("input", "parameter"))):
            comp = components.get(elem)
            if comp is None:
                problems.append(f"connection {c}: unknown {role} element {elem!r}")
                continue
            port = comp.connector(conn)
            if port is None:
                problems.append(f"connection {c}: {elem} has no connector {conn!r}")
            elif port.kind not in kinds:
                problems.append(f"connection {c}: {elem}.{conn} is an {port.kind}, "
                                f"a connection {role} must be {' or '.join(kinds)}")
        ports = [components[e].connector(n) for e, n in ((c.start_element, c.start_connector),
                                                        (c.end_element, c.end_connector))
                 if e in components]
        if len(ports) == 2 and None not in ports and ports[0].type != ports[1].type:
            problems.append(f"connection {c}: connects a {ports[0].type} to a {ports[1].type}")
        key = (c.end_element, c.end_connector)
        if key in sources:
            problems.append(f"input {c.end_element}.{c.end_connector} has two sources: "
                            f"{sources[key]} and {c}")
        sources[key] = c
    return problems


def with_parameters(system: SystemDescription, values: dict) -> SystemDescription:
    """A copy of ``system`` with parameter values overridden, given as
    ``{"Component.variable": value}`` (applied after the component's own parameter sets)."""
    components = dict(system.components)
    problems = []
    for key, value in values.items():
        name, _, variable = key.partition(".")
        comp = components.get(name)
        if comp is None or not variable:
            problems.append(f"parameter {key!r}: no component {name!r} in {system.name}")
            continue
        components[name] = dataclasses.replace(comp, parameters={**comp.parameters,
                                                                 variable: value})
    if problems:
        raise SystemDescriptionError(problems)
    return dataclasses.replace(system, components=components)
