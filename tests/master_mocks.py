"""Tiny FMUs to test the master without the robot (as libcosim tests its algorithms with mock
slaves), built with pythonfmu, and a writer for the SSP system descriptions that wire them.

Each mock is a few lines of pythonfmu (``SOURCES``), with its ModelStructure dependencies and
units written into the model description (pythonfmu writes neither):

=========== ======================================================== ===================
mock        behaviour (t: communication point, h: step)              feedthrough
=========== ======================================================== ===================
Ramp        y = a + b t   (unit m)                                   (no inputs)
Gain        y = k u + bias (u, y in m)                               y <- u
Integrator  x(t + h) = x(t) + h u, x(0) = x0 (u in m, x in m.s)      none
Fault       y = t until t_fail; then, by ``mode``: 1 fmi2DoStep      (no inputs)
            returns fmi2Discard with a logged error, 2 raises
            (pythonfmu: fmi2Error), 3 y = NaN
Counter     n = steps done (Integer), odd = n is odd (Boolean),      (no inputs)
            label = prefix + str(n) (String), scaled = n * by (Real)
Sink        echoes Integer, Boolean and String inputs: n_seen,       all <- all
            odd_seen, label_seen, label_length
Probe       cost: an output that counts how often it is read;       (no inputs)
            reads: that count (Integer)
=========== ======================================================== ===================
"""
from __future__ import annotations

import sys
import textwrap
from pathlib import Path
from xml.sax.saxutils import quoteattr

COMMON = '''
import math
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

C, V = Fmi2Causality, Fmi2Variability
BASE = {"m": {"m": "1"}, "m.s": {"m": "1", "s": "1"}, "s": {"s": "1"}, "1": {}}


class Mock(Fmi2Slave):
    """A slave whose model description declares DEPENDS (output -> inputs it depends on; an
    output not listed depends on no input) and UNITS (variable -> unit)."""

    DEPENDS: dict = {}
    UNITS: dict = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t = 0.0

    def add(self, kind, name, causality, variability=None, getter=None, **kw):
        if variability is None:
            variability = (V.fixed if causality == C.parameter
                           else V.continuous if kind is Real else V.discrete)
        if causality == C.output and getter is None:
            getter = lambda: getattr(self, name)
        self.register_variable(kind(name, causality=causality, variability=variability,
                                    getter=getter, **kw), nested=False)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t = start_time

    def to_xml(self, model_options={}):
        root = super().to_xml(model_options)
        names = [v.name for v in self.vars.values()]
        index = {n: str(i + 1) for i, n in enumerate(names)}
        for unknown in root.find("ModelStructure/Outputs"):
            name = names[int(unknown.get("index")) - 1]
            unknown.set("dependencies", " ".join(index[d] for d in self.DEPENDS.get(name, [])))
        for sv in root.find("ModelVariables"):
            if sv.get("name") in self.UNITS:
                sv.find("Real").set("unit", self.UNITS[sv.get("name")])
        if self.UNITS:
            defs = Element("UnitDefinitions")
            for unit in sorted(set(self.UNITS.values())):
                SubElement(SubElement(defs, "Unit", {"name": unit}), "BaseUnit", BASE[unit])
            root.insert(list(root).index(root.find("CoSimulation")) + 1, defs)
        return root
'''

SOURCES = {
    "Ramp": '''
class Ramp(Mock):
    UNITS = {"y": "m"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a, self.b = 0.0, 1.0
        self.add(Real, "a", C.parameter, start=0.0)
        self.add(Real, "b", C.parameter, start=1.0)
        self.add(Real, "y", C.output, getter=lambda: self.a + self.b * self.t)

    def do_step(self, t, h):
        self.t = t + h
        return True
''',
    "Gain": '''
class Gain(Mock):
    DEPENDS = {"y": ["u"]}
    UNITS = {"u": "m", "y": "m", "k": "1"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.bias, self.u = 1.0, 0.0, 0.0
        self.add(Real, "k", C.parameter, start=1.0)
        self.add(Real, "bias", C.parameter, start=0.0)
        self.add(Real, "u", C.input, start=0.0)
        self.add(Real, "y", C.output, getter=lambda: self.k * self.u + self.bias)

    def do_step(self, t, h):
        return True
''',
    "Integrator": '''
class Integrator(Mock):
    UNITS = {"u": "m", "x": "m.s", "x0": "m.s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x0, self.u, self.x = 0.0, 0.0, 0.0
        self.add(Real, "x0", C.parameter, start=0.0)
        self.add(Real, "u", C.input, start=0.0)
        self.add(Real, "x", C.output)

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, t, h):
        self.x = self.x + h * self.u
        return True
''',
    "Fault": '''
class Fault(Mock):
    UNITS = {"y": "m"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t_fail, self.mode = 1.0, 1
        self.add(Real, "t_fail", C.parameter, start=1.0)
        self.add(Integer, "mode", C.parameter, start=1)
        self.add(Real, "y", C.output, getter=lambda: math.nan if self.mode == 3
                 and self.t >= self.t_fail - 1e-12 else self.t)

    def do_step(self, t, h):
        if t + h > self.t_fail + 1e-12 and self.mode in (1, 2):
            message = f"refusing the step from t = {t} s: t_fail = {self.t_fail} s"
            if self.mode == 2:
                raise RuntimeError(message)
            self.log(message, Fmi2Status.error)
            return False
        self.t = t + h
        return True
''',
    "Counter": '''
class Counter(Mock):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n, self.by, self.prefix, self.invert = 0, 1, "n=", False
        self.add(Integer, "by", C.parameter, start=1)
        self.add(String, "prefix", C.parameter, start="n=")
        self.add(Boolean, "invert", C.parameter, start=False)
        self.add(Integer, "n", C.output)
        self.add(Boolean, "odd", C.output, getter=lambda: (self.n % 2 == 1) != self.invert)
        self.add(String, "label", C.output, getter=lambda: f"{self.prefix}{self.n}")
        self.add(Real, "scaled", C.output, getter=lambda: float(self.n * self.by))

    def do_step(self, t, h):
        self.n += 1
        return True
''',
    "Sink": '''
class Sink(Mock):
    DEPENDS = {"n_seen": ["n"], "odd_seen": ["odd"], "label_seen": ["label"],
               "label_length": ["label"]}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n, self.odd, self.label = 0, False, ""
        self.add(Integer, "n", C.input, start=0)
        self.add(Boolean, "odd", C.input, start=False)
        self.add(String, "label", C.input, start="")
        self.add(Integer, "n_seen", C.output, getter=lambda: self.n)
        self.add(Boolean, "odd_seen", C.output, getter=lambda: self.odd)
        self.add(String, "label_seen", C.output, getter=lambda: self.label)
        self.add(Integer, "label_length", C.output, getter=lambda: len(self.label))

    def do_step(self, t, h):
        return True
''',
    "Mixer": '''
class Mixer(Mock):
    DEPENDS = {"y": ["a", "b", "c"]}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a, self.b, self.c = 0.0, 0.0, 0.0
        for name in "abc":
            self.add(Real, name, C.input, start=0.0)
        self.add(Real, "y", C.output, getter=lambda: self.a + 10.0 * self.b + 100.0 * self.c)

    def do_step(self, t, h):
        return True
''',
    "Probe": '''
class Probe(Mock):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.count = 0
        self.add(Real, "cost", C.output, getter=self._cost)
        self.add(Integer, "reads", C.output, getter=lambda: self.count)

    def _cost(self):
        self.count += 1
        return float(self.count)

    def do_step(self, t, h):
        return True
''',
}


def build_mocks(out: Path) -> dict[str, Path]:
    """Build every mock into ``out/<Name>.fmu``; return ``{name: path}``."""
    from pythonfmu import FmuBuilder

    out.mkdir(parents=True, exist_ok=True)
    scripts = out / "scripts"
    scripts.mkdir(exist_ok=True)
    fmus = {}
    for name, source in SOURCES.items():
        module = f"cosim_mock_{name.lower()}"  # unique: all pythonfmu FMUs share one interpreter
        script = scripts / f"{module}.py"
        script.write_text(textwrap.dedent(COMMON) + textwrap.dedent(source))
        path_before = list(sys.path)
        try:
            fmus[name] = Path(FmuBuilder.build_FMU(script, dest=out / f"{name}.fmu",
                                                   needsExecutionTool=False))
        finally:
            sys.path[:] = path_before
            sys.modules.pop(module, None)  # the FMU imports its own copy when instantiated
    return fmus


def _value_element(value, unit: str | None = None) -> str:
    if isinstance(value, tuple):  # (SSV type, raw text): any text, for the strictness tests
        kind, text = value
    elif isinstance(value, bool):
        kind, text = "Boolean", "true" if value else "false"
    elif isinstance(value, int):
        kind, text = "Integer", str(value)
    elif isinstance(value, float):
        kind, text = "Real", repr(value)
    else:
        kind, text = "String", str(value)
    extra = f" unit={quoteattr(unit)}" if unit else ""
    return f"<ssv:{kind} value={quoteattr(text)}{extra}/>"


def write_ssv(path: Path, values: dict, units: dict | None = None) -> Path:
    """An .ssv parameter set; a value may be ``(type, text)`` to write any text."""
    units = units or {}
    rows = "".join(f'<ssv:Parameter name={quoteattr(n)}>{_value_element(v, units.get(n))}'
                   "</ssv:Parameter>" for n, v in values.items())
    path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet '
                    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
                    f'version="1.0" name="{path.stem}"><ssv:Parameters>{rows}</ssv:Parameters>'
                    "</ssv:ParameterSet>\n")
    return path


def write_ssd(folder: Path, components: dict, connections: list[str], stop: float = 0.1,
              step: float = 0.01, parameters: dict | None = None, units: dict | None = None,
              name: str = "SystemStructure") -> Path:
    """Write ``folder/<name>.ssd`` wiring mock FMUs.

    ``components``: ``{instance: fmu path}``; the connectors are every input and output of the
    FMU (types from its model description; ``units`` ``{"A.y": "m"}`` adds SSD units).
    ``connections``: ``"A.y -> B.u"``. ``parameters``: ``{instance: {name: value}}``, written
    to ``folder/<instance>.ssv`` and bound to the instance."""
    from fmpy import read_model_description

    folder.mkdir(parents=True, exist_ok=True)
    units, parameters = units or {}, parameters or {}
    elements = []
    for inst, fmu in components.items():
        md = read_model_description(str(fmu))
        ports = []
        for v in md.modelVariables:
            if v.causality in ("input", "output"):
                unit = units.get(f"{inst}.{v.name}")
                attr = f" unit={quoteattr(unit)}" if unit else ""
                ports.append(f'<ssd:Connector name={quoteattr(v.name)} kind="{v.causality}">'
                             f"<ssc:{v.type}{attr}/></ssd:Connector>")
        binding = ""
        if inst in parameters:
            write_ssv(folder / f"{inst}.ssv", parameters[inst])
            binding = (f'<ssd:ParameterBindings><ssd:ParameterBinding source="{inst}.ssv"/>'
                       "</ssd:ParameterBindings>")
        elements.append(f'<ssd:Component name="{inst}" source="{Path(fmu).resolve()}" '
                        f'type="application/x-fmu-sharedlibrary"><ssd:Connectors>'
                        f'{"".join(ports)}</ssd:Connectors>{binding}</ssd:Component>')
    wires = []
    for c in connections:
        (a, b), (c_, d) = (side.strip().split(".", 1) for side in c.split("->"))
        wires.append(f'<ssd:Connection startElement="{a}" startConnector="{b}" '
                     f'endElement="{c_}" endConnector="{d}"/>')
    ssd = folder / f"{name}.ssd"
    ssd.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
        'xmlns:osp="https://opensimulationplatform.com/SSP/OSPAnnotations" '
        f'version="1.0" name="{name}"><ssd:System name="mock"><ssd:Elements>'
        f'{"".join(elements)}</ssd:Elements>'
        # SSP 1.0: ssd:Connections holds at least one connection (the schema refuses it empty)
        + (f'<ssd:Connections>{"".join(wires)}</ssd:Connections>' if wires else "")
        + f'</ssd:System><ssd:DefaultExperiment startTime="0.0" '
        f'stopTime="{stop!r}"><ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">'
        f'<osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step!r}"/></osp:Algorithm>'
        "</ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>"
        "</ssd:SystemStructureDescription>\n")
    return ssd
