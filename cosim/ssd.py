"""Reading an SSP system description (SSP 1.0 ``.ssd`` with ``.ssv`` parameter sets).

``read_system_description(path, variant)`` takes an ``.ssp`` archive, a folder holding
``SystemStructure.ssd``, or an ``.ssd`` file, and returns typed, immutable dataclasses named as
in the standard. Every ``.ssd`` and ``.ssv`` file (and every parameter set inline in an SSD) is
first validated with lxml against the SSP 1.0 XML schemas of the Modelica Association
(``cosim/schemas/``, BSD-2-Clause): required attributes, the lexical forms of ``xs:double``,
``xs:int`` and ``xs:boolean``, enumerations and the elements' order are the schema's. A file
that fails is reported with the schema's reason, one line per error naming the file, the line
and the element, and is read no further. What no schema says is checked here: an element this
reader does not implement (a nested system, a signal dictionary, a parameter mapping, a unit
conversion on a connection, ...) is refused instead of ignored; the version must be 1.0 (the
schema takes any 1.x); a missing FMU or parameter file, a connection to an unknown component or
connector, an input with two sources, a value given twice. Problems are collected and raised
together in one ``SystemDescriptionError``. Checks that need the FMUs' model descriptions
(types, causalities, units, parameter values) live in ``cosim.checks``.
"""
from __future__ import annotations

import atexit
import dataclasses
import difflib
import functools
import math
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
SSM = "{http://ssp-standard.org/SSP1/SystemStructureParameterMapping}"
OSP = "{https://opensimulationplatform.com/SSP/OSPAnnotations}"
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
BASE_UNIT = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
#: The SSP 1.0 schemas (the standard's own files, unchanged; their licence is in each file)
SCHEMAS = Path(__file__).resolve().parent / "schemas"
SSD_SCHEMA = "SystemStructureDescription.xsd"
SSV_SCHEMA = "SystemStructureParameterValues.xsd"

# XML Schema lexical forms (after whitespace collapse), XSD 1.0 part 2, 3.2.5, 3.3.17, 3.2.2:
# for texts no schema validates (an OSP annotation's baseStepSize, values given as texts).
_DOUBLE = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?INF|NaN")
_INT = re.compile(r"[+-]?\d+")
_BOOLEAN = {"true": True, "1": True, "false": False, "0": False}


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
    """A component's port: name (the FMU variable), kind (input/output/parameter/...), type
    (None if the SSD does not say: the FMU's type applies) and unit (None if not given)."""

    name: str
    kind: str
    type: str | None
    unit: str | None = None


@dataclass(frozen=True)
class ParameterSource:
    """Where a parameter value came from: the SSV element's type (Real, Integer, ...; None for
    a value given through ``with_parameters``), its unit attribute, and the file and element
    (``origin``), for error messages. ``text``: the value is a text still to be read as the
    variable's type (``--set``; ``cosim.checks.typed_texts`` does it once the FMUs are known)."""

    type: str | None
    unit: str | None
    origin: str
    text: bool = False


@dataclass(frozen=True)
class Component:
    """An FMU instance: name, absolute path of its FMU, connectors, bound parameter values
    (``parameters``: name -> float, int, bool or str) and where each came from."""

    name: str
    source: Path
    connectors: tuple[Connector, ...]
    parameters: dict = field(default_factory=dict)
    parameter_sources: dict = field(default_factory=dict)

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
    """A whole system: components by name (in file order), connections, default experiment,
    and the SSD's unit definitions (name -> base-unit exponents, factor and offset)."""

    name: str
    components: dict[str, Component]
    connections: tuple[Connection, ...]
    experiment: DefaultExperiment
    path: Path
    units: dict = field(default_factory=dict)


# -- files ----------------------------------------------------------------------------------
#: extraction folder -> the .ssp it came from, to name files as "x.ssp:parameters/a.ssv".
_ARCHIVES: dict[Path, Path] = {}


def display(path: Path) -> str:
    """``path`` as a user knows it: inside an extracted .ssp as ``archive.ssp:member``."""
    path = Path(path)
    for folder, ssp in _ARCHIVES.items():
        if path.is_relative_to(folder):
            return f"{ssp}:{path.relative_to(folder).as_posix()}"
    return str(path)


def _extract(ssp: Path) -> Path:
    """Extract an .ssp once per process and content (path, size, mtime); removed at exit."""
    stat = ssp.stat()
    return _extract_cached(ssp.resolve(), stat.st_size, stat.st_mtime_ns, str(ssp))


@functools.lru_cache(maxsize=16)
def _extract_cached(ssp: Path, size: int, mtime_ns: int, shown: str) -> Path:
    folder = Path(tempfile.mkdtemp(prefix="ssp_"))
    atexit.register(shutil.rmtree, folder, True)
    try:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(folder)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError) as exc:
        shutil.rmtree(folder, ignore_errors=True)
        raise SystemDescriptionError(
            [f"{shown}: not a readable SSP archive (a zip file): {exc}"]) from None
    _ARCHIVES[folder] = Path(shown)
    return folder


def locate_ssd(path: Path | str, variant: str | None = None) -> Path:
    """Path of the ``.ssd`` to read: ``variant.ssd`` (default ``SystemStructure.ssd``) inside an
    ``.ssp`` (extracted to a temporary folder) or a folder, or ``path`` itself if an ``.ssd``
    (then ``variant``, if given, must be that file's own name: an ``.ssd`` holds one variant)."""
    path = Path(path)
    if variant is not None and (not variant or Path(variant).name != variant
                                or variant.startswith(".") or "\\" in variant):
        raise SystemDescriptionError([f"variant {variant!r}: must be the plain name of an "
                                      ".ssd file of the system (no folder, no leading dot)"])
    if not path.exists():
        raise SystemDescriptionError([f"system description {path} does not exist"])
    if path.is_file() and path.suffix == ".ssd":
        if variant is not None and variant != path.stem:
            raise SystemDescriptionError([
                f"variant {variant!r} cannot apply to {path}: an .ssd file is one variant "
                f"({path.stem}); give the .ssp or the folder that holds {variant}.ssd"])
        return path
    if path.is_file() and path.suffix != ".ssp":
        raise SystemDescriptionError([f"{path}: not a system description (give an .ssp, an "
                                      ".ssd, or a folder holding SystemStructure.ssd)"])
    folder = _extract(path) if path.is_file() else path
    ssd = folder / f"{variant or 'SystemStructure'}.ssd"
    if not ssd.is_file():
        found = sorted(p.stem for p in folder.glob("*.ssd"))
        raise SystemDescriptionError([f"{path}: no variant {ssd.name}; it has {found}"])
    return ssd


def _parse(path: Path, problems: list[str], schema: str):
    """The root element of an XML file valid against ``schema``, or None (with the problems)
    if it cannot be read, is not well-formed or is not valid.

    expat (ElementTree) reads it first: it refuses entity expansion bombs and external
    entities; lxml then validates the same bytes, with entities left unresolved and no
    network."""
    try:
        data = path.read_bytes()
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        problems.append(f"{display(path)}: not well-formed XML: {exc}")
        return None
    except OSError as exc:
        problems.append(f"{display(path)}: cannot be read: {exc.strerror or exc}")
        return None
    errors = _schema_errors(data, schema, display(path))
    problems += errors
    return None if errors else root


@functools.lru_cache(maxsize=None)
def _schema(name: str):
    from lxml import etree
    return etree.XMLSchema(etree.parse(str(SCHEMAS / name)))


def _schema_errors(data: bytes, schema: str, file: str) -> list[str]:
    """The schema's errors in the XML text ``data``, one line each: file, line, the nearest
    element with a name (where the error is), the schema's reason. An SSD's inline parameter
    sets (which SSP 1.0's XSD 1.0 schema leaves unchecked) are validated as .ssv files are."""
    from lxml import etree
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    doc = etree.fromstring(data, parser).getroottree()
    checked = [(doc, _schema(schema))]
    if schema == SSD_SCHEMA:
        checked += [(etree.ElementTree(element), _schema(SSV_SCHEMA)) for element in
                     doc.iterfind(f".//{SSD}ParameterValues/{SSV}ParameterSet")]
    lines = []
    for tree, xsd in checked:
        if xsd.validate(tree):
            continue
        names = {**_PREFIXES, **{k: v for k, v in tree.getroot().nsmap.items() if k}}
        for error in xsd.error_log:
            try:
                found = tree.xpath(error.path, namespaces=names) if error.path else []
            except etree.XPathError:  # a prefix declared below the root: name no element
                found = []
            lines.append(f"{file}:{error.line}: "
                         + (_named(found[0], file) if found else "")
                         + _short(error.message))
    return lines


_PREFIXES = {"ssd": SSD[1:-1], "ssc": SSC[1:-1], "ssv": SSV[1:-1], "ssm": SSM[1:-1]}


def _named(element, file: str) -> str:
    """``"ssv:Parameter name='k': "`` for the element or its nearest ancestor with a name."""
    node = element
    while node is not None and node.get("name") is None:
        node = node.getparent()
    return _where(file, element if node is None else node).removeprefix(f"{file}: ") + ": "


def _short(message: str) -> str:
    """A schema message with ``{namespace}`` written as its SSP prefix."""
    for prefix, ns in _PREFIXES.items():
        message = message.replace(f"{{{ns}}}", f"{prefix}:")
    return message


# -- values ------------------------------------------------------------------------------------
def _where(file: str, node: ET.Element) -> str:
    label = node.tag.split("}")[-1]
    prefix = {SSD: "ssd:", SSC: "ssc:", SSV: "ssv:", OSP: "osp:"}.get(
        node.tag[:node.tag.find("}") + 1], "")
    name = node.get("name")
    return f"{file}: {prefix}{label}" + (f" name={name!r}" if name is not None else "")


def typed_value(kind: str, text: str):
    """``text`` as the SSP value type ``kind`` (Real -> float, Integer -> int, Boolean ->
    bool, String/Enumeration -> str); ValueError naming the expected form. In a file the
    schema has checked the form already; texts from elsewhere are checked here."""
    collapsed = " ".join(text.split()) if kind not in ("String",) else text
    if kind == "Real":
        if not _DOUBLE.fullmatch(collapsed):
            raise ValueError("is not an xs:double (a decimal or scientific number, INF, -INF "
                             "or NaN)")
        return float(collapsed.replace("INF", "inf"))
    if kind == "Integer":
        if not _INT.fullmatch(collapsed) or not -2**31 <= int(collapsed) < 2**31:
            raise ValueError("is not an xs:int (a whole number in [-2^31, 2^31 - 1])")
        return int(collapsed)
    if kind == "Boolean":
        if collapsed not in _BOOLEAN:
            raise ValueError('is not an xs:boolean ("true", "false", "1" or "0")')
        return _BOOLEAN[collapsed]
    return text


def _finite(node, attribute: str, file: str, problems: list[str], default: float | None = None,
            positive: bool = False) -> float | None:
    """A schema-valid xs:double attribute as a float (``default`` if absent), which must be
    finite (and > 0 if ``positive``): xs:double admits NaN and INF, a time or step may not."""
    text = node.get(attribute)
    if text is None:
        return default
    value = typed_value("Real", text)
    if not math.isfinite(value) or (positive and value <= 0):
        problems.append(f"{_where(file, node)}: {attribute}={text!r} must be a finite number"
                        + (" > 0" if positive else ""))
        return default
    return value


def _refuse_unsupported(node, file: str, problems: list[str], allowed: set[str]) -> None:
    """A problem for every child element that is neither ``allowed`` nor an annotation: SSP
    elements the schema admits and this master does not implement."""
    for child in node:
        tag = child.tag if isinstance(child.tag, str) else ""
        if tag not in allowed and tag not in (f"{SSD}Annotations", f"{SSC}Annotations"):
            problems.append(f"{_where(file, node)}: element {_qname(tag)} is not supported "
                            "by this master")


def _qname(tag: str) -> str:
    for ns, prefix in ((SSD, "ssd:"), (SSC, "ssc:"), (SSV, "ssv:"), (SSM, "ssm:")):
        if tag.startswith(ns):
            return prefix + tag[len(ns):]
    return tag


def _check_version(root, file: str, problems: list[str]) -> None:
    """SSP 1.0 exactly: the schema's pattern admits any 1.x."""
    version = root.get("version")
    if version != "1.0":
        problems.append(f"{_where(file, root)}: version={version!r}; this reader implements "
                        "SSP 1.0")


# -- parameter sets ---------------------------------------------------------------------------
def parameter_values(parameter_set: ET.Element, file: str = "ssv:ParameterSet",
                     problems: list[str] | None = None,
                     sources: dict | None = None) -> dict:
    """Values of a schema-valid ssv:ParameterSet element by parameter name (float, int, bool
    or str).

    Problems are appended to ``problems``; if it is None they are raised as a
    SystemDescriptionError. ``sources`` (if given) receives a ParameterSource per name."""
    own = problems is None
    problems = [] if own else problems
    _check_version(parameter_set, file, problems)
    values: dict = {}
    for p in parameter_set.iter(f"{SSV}Parameter"):
        name = p.get("name")
        (node,) = [c for c in p if isinstance(c.tag, str) and c.tag != f"{SSV}Annotations"]
        kind = node.tag.removeprefix(SSV)
        if kind == "Binary":
            problems.append(f"{_where(file, p)}: value element ssv:{kind} is not supported")
            continue
        text = node.get("value")
        if name in values:
            problems.append(f"{_where(file, p)}: given twice in one parameter set")
        values[name] = typed_value(kind, text)
        if sources is not None:
            sources[name] = ParameterSource(kind, node.get("unit"), f"{file} ({name})")
    if own and problems:
        raise SystemDescriptionError(problems)
    return values


def read_parameter_set(path: Path, problems: list[str] | None = None,
                       sources: dict | None = None) -> dict:
    """Values of an ``.ssv`` file by parameter name (see ``parameter_values``)."""
    own = problems is None
    problems = [] if own else problems
    root = _parse(path, problems, SSV_SCHEMA)
    values = {} if root is None else parameter_values(root, display(path), problems, sources)
    if own and problems:
        raise SystemDescriptionError(problems)
    return values


# -- system structure -------------------------------------------------------------------------
def _connector(c) -> Connector:
    types = [child for child in c if isinstance(child.tag, str) and child.tag.startswith(SSC)
             and child.tag != f"{SSC}Annotations"]
    ctype = types[0].tag.removeprefix(SSC) if types else None
    unit = types[0].get("unit") if types else None
    return Connector(c.get("name"), c.get("kind"), ctype, unit)


def _component(node, base: Path, file: str, problems: list[str]) -> Component:
    name, src = node.get("name"), node.get("source")
    ctype = node.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        problems.append(f"{_where(file, node)}: type={ctype!r}; this master runs FMUs "
                        f"({FMU_TYPE}) only")
    if node.get("implementation", "CoSimulation") not in ("CoSimulation", "any"):
        problems.append(f"{_where(file, node)}: implementation="
                        f"{node.get('implementation')!r}; this master runs co-simulation")
    source = (base / src).resolve()
    if not source.is_file():
        problems.append(f"component {name}: FMU {src!r} not found ({display(source)})")
    connectors = [_connector(c) for c in node.iter(f"{SSD}Connector")]
    seen = set()
    for c in connectors:
        if c.name in seen:
            problems.append(f"{file}: component {name}: connector {c.name!r} defined twice")
        seen.add(c.name)
    parameters: dict = {}
    sources: dict = {}
    for binding in node.iter(f"{SSD}ParameterBinding"):
        _parameter_binding(binding, base, file, problems, parameters, sources, name)
    return Component(name, source, tuple(connectors), parameters, sources)


def _parameter_binding(binding, base: Path, file: str, problems: list[str],
                       parameters: dict, sources: dict, component: str) -> None:
    where = f"{file}: component {component}: ssd:ParameterBinding"
    if binding.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
        problems.append(f"{where}: type={binding.get('type')!r} is not supported "
                        f"(only {PARAMETER_SET_TYPE})")
        return
    for attribute, default in (("prefix", ""), ("sourceBase", "SSD")):
        if binding.get(attribute, default) != default:
            problems.append(f"{where}: {attribute}={binding.get(attribute)!r} is not supported")
            return
    if binding.find(f"{SSD}ParameterMapping") is not None:
        problems.append(f"{where}: ssd:ParameterMapping is not supported")
        return
    ssv = binding.get("source")
    if ssv is None:
        inline = binding.find(f"{SSD}ParameterValues/{SSV}ParameterSet")
        if inline is None:
            problems.append(f"{where}: neither a source nor inline ssd:ParameterValues")
            return
        parameters.update(parameter_values(inline, f"{file} (inline parameter set)", problems,
                                           sources))
        return
    ssv_path = base / ssv
    if not ssv_path.is_file():
        problems.append(f"component {component}: parameter set {ssv!r} not found")
        return
    parameters.update(read_parameter_set(ssv_path, problems, sources))


def _experiment(root, file: str, problems: list[str]) -> DefaultExperiment:
    node = root.find(f"{SSD}DefaultExperiment")
    if node is None:
        return DefaultExperiment()
    start = _finite(node, "startTime", file, problems, 0.0)
    stop = _finite(node, "stopTime", file, problems)
    if stop is not None and start is not None and stop <= start:
        problems.append(f"{_where(file, node)}: stopTime={stop!r} must be > startTime={start!r}")
    return DefaultExperiment(start, stop, _step_size(node, file, problems))


def _step_size(experiment, file: str, problems: list[str]) -> float | None:
    """The communication step of OSP's annotation (osp:FixedStepAlgorithm baseStepSize, as
    libcosim reads it), if there is one. An annotation's content is no SSP schema's (the
    schema lets it pass unchecked), so its attribute is checked here."""
    node = experiment.find(f".//{OSP}FixedStepAlgorithm")
    if node is None:
        return None
    text = node.get("baseStepSize")
    if text is None:
        problems.append(f"{_where(file, node)}: required attribute baseStepSize is missing")
        return None
    try:
        typed_value("Real", text)
    except ValueError as exc:
        problems.append(f"{_where(file, node)}: baseStepSize={text!r} {exc}")
        return None
    return _finite(node, "baseStepSize", file, problems, positive=True)


def _units(root) -> dict:
    units = {}
    for unit in root.iterfind(f"{SSD}Units/{SSC}Unit"):
        base = unit.find(f"{SSC}BaseUnit")
        exponents = [int(base.get(attribute, "0")) for attribute in BASE_UNIT]
        factor = typed_value("Real", base.get("factor", "1"))
        offset = typed_value("Real", base.get("offset", "0"))
        units[unit.get("name")] = (*exponents, factor, offset)
    return units


def read_system_description(path: Path | str, variant: str | None = None) -> SystemDescription:
    """Read and check a system description; raise SystemDescriptionError listing all problems."""
    ssd = locate_ssd(path, variant)
    file = display(ssd)
    problems: list[str] = []
    root = _parse(ssd, problems, SSD_SCHEMA)
    if root is None:
        raise SystemDescriptionError(problems)
    _check_version(root, file, problems)
    system = root.find(f"{SSD}System")
    if system.find(f"{SSD}Connectors") is not None:
        problems.append(f"{file}: ssd:System has connectors of its own; this master runs "
                        "closed systems (every connection between two components)")
    elements = system.find(f"{SSD}Elements")
    if elements is not None:
        _refuse_unsupported(elements, file, problems, {f"{SSD}Component"})
    components = {}
    for node in system.iterfind(f"{SSD}Elements/{SSD}Component"):
        comp = _component(node, ssd.parent, file, problems)
        if comp.name in components:
            problems.append(f"component {comp.name}: defined twice")
        components[comp.name] = comp
    connections = []
    for c in system.iterfind(f"{SSD}Connections/{SSD}Connection"):
        ends = [c.get(a) for a in ("startElement", "startConnector", "endElement",
                                   "endConnector")]
        if ends[0] is None or ends[2] is None:
            problems.append(f"{file}: ssd:Connection to {ends[1] if ends[0] is None else ends[3]}"
                            " without startElement/endElement: system connectors are not "
                            "supported")
            continue
        _refuse_unsupported(c, file, problems, set())
        connections.append(Connection(*ends))
    problems += _check_connections(components, connections)
    experiment = _experiment(root, file, problems)
    units = _units(root)
    if problems:
        raise SystemDescriptionError(problems)
    return SystemDescription(system.get("name") or root.get("name"), components,
                             tuple(connections), experiment, ssd, units)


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
        if (len(ports) == 2 and None not in ports and None not in (ports[0].type, ports[1].type)
                and ports[0].type != ports[1].type):
            problems.append(f"connection {c}: connects {ports[0].type} to {ports[1].type}")
        key = (c.end_element, c.end_connector)
        if key in sources:
            problems.append(f"input {c.end_element}.{c.end_connector} has two sources: "
                            f"{sources[key]} and {c}")
        sources[key] = c
    return problems


def with_parameters(system: SystemDescription, values: dict, origin: str = "override",
                    texts: bool = False) -> SystemDescription:
    """A copy of ``system`` with parameter values overridden, given as
    ``{"Component.variable": value}`` (applied after the component's own parameter sets; the
    values are checked against the FMUs' types when a CoSimulation is made of it, as .ssv
    values are, and a name that is not a variable of the FMU is refused with the nearest
    names). ``texts``: the values are texts (``--set``), read as the variable's type then
    (xs:double, xs:int, xs:boolean, an enumeration's item or number; ``typed_value``).
    ``origin`` names where the values came from in error messages."""
    components = dict(system.components)
    problems = []
    for key, value in values.items():
        name, _, variable = key.partition(".")
        comp = components.get(name)
        if comp is not None and not variable:
            problems.append(f"parameter {key!r} ({origin}): names a component, not one of its "
                            f"variables ({name}.<variable>)")
            continue
        if comp is None:
            near = difflib.get_close_matches(name, list(components), n=3)
            problems.append(f"parameter {key!r} ({origin}): no component {name!r} in "
                            f"{system.name}" + (f"; nearest: {', '.join(near)}" if near else "")
                            + f" (components: {', '.join(components)}; a parameter is "
                            "named Component.variable)")
            continue
        if texts and not isinstance(value, str):
            raise TypeError(f"parameter {key!r}: texts=True takes text values, not "
                            f"{type(value).__name__}")
        components[name] = dataclasses.replace(
            comp, parameters={**comp.parameters, variable: value},
            parameter_sources={**comp.parameter_sources,
                               variable: ParameterSource(None, None, f"{origin} {key}", texts)})
    if problems:
        raise SystemDescriptionError(problems)
    return dataclasses.replace(system, components=components)
