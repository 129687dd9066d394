"""A validated campaign: the file's entries checked against the SSP and resolved.

``load(path)`` reads the file (``campaigns.schema``), then checks every name against the SSP's
components and the FMUs' model descriptions (settable parameters of the right type, recordable
outputs, matching units), resolves globs, nominal values and units, and returns a ``Campaign``.
All problems, of shape and against the SSP, are raised at once in one ``CampaignError``, one
line each naming the key, the value and the rule:
``parameters.'Plant.base.mass'.relative = [1.2, 0.8]: low must be < high``.
"""
from __future__ import annotations

import dataclasses
import fnmatch
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import CampaignError
from .metrics import FUNCTIONS, Metric, Signal
from .sampling import Spec
from .schema import DEFAULT_TIMEOUT, MetricTable, SpecTable, is_finite, location, read_file

ARM_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+]*\Z")  # used in file and column names


#: The most runs (samples x designs) a campaign may define: sized before anything is built,
#: so a 1e9-sample campaign is refused with its count instead of a MemoryError.
MAX_RUNS = 10_000_000


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file. ``designs``: ``{name: {"Component.variable": value}}``, every
    sample is run once per design; ``stop``, ``step`` and ``timeout`` in s."""

    path: Path
    name: str
    ssp: Path
    variant: str | None
    seed: int
    samples: int
    stop: float
    step: float
    designs: dict
    specs: tuple[Spec, ...]
    metrics: tuple[Metric, ...]
    fixed: dict = field(default_factory=dict)
    timeout: float = DEFAULT_TIMEOUT
    worst_by: tuple[str, ...] = ()
    worst_count: int = 5
    scatter: tuple[str, ...] = ()
    compare: tuple[tuple[str, str], ...] = ()

    @property
    def random(self) -> list[Spec]:
        return [s for s in self.specs if s.distribution != "grid"]

    @property
    def grid(self) -> list[Spec]:
        return [s for s in self.specs if s.distribution == "grid"]

    @property
    def n_samples(self) -> int:
        """Total number of samples: grid points × random draws."""
        return math.prod(len(s.values) for s in self.grid) * self.samples

    def metric_columns(self) -> list[str]:
        return [c for m in self.metrics for c in m.columns]

    def metric_units(self) -> dict[str, str]:
        return {c: u for m in self.metrics for c, u in zip(m.columns, m.units)}

    def fingerprint(self, ssp_sha256: str) -> dict:
        """What makes two runs' rows comparable (a resumed campaign must match it)."""
        return {"seed": self.seed, "samples": self.samples, "designs": self.designs,
                "stop": self.stop, "step": self.step, "variant": self.variant,
                "specs": [dataclasses.asdict(s) for s in self.specs], "fixed": self.fixed,
                "metrics": [dataclasses.asdict(m) for m in self.metrics],
                "ssp_sha256": ssp_sha256}


# -- checks against the system --------------------------------------------------------------
class _System:
    """The SSP's components and their FMUs' variables, for name, type and unit checks."""

    def __init__(self, system):
        from fmpy import read_model_description
        self.system = system
        self.variables = {
            name: {v.name: v for v in read_model_description(str(comp.source),
                                                             validate=False).modelVariables}
            for name, comp in system.components.items()}

    def matches(self, key: str) -> tuple[list, str | None]:
        """The variables behind ``Component.pattern`` (a glob allowed), or a problem text."""
        comp, _, pattern = key.partition(".")
        if not pattern:
            return [], "must be Component.variable (a glob such as Controller.G.* is allowed)"
        if comp not in self.variables:
            return [], (f"no component {comp!r} in the system (it has "
                        f"{', '.join(self.variables)})")
        if any(ch in pattern for ch in "*?["):
            found = [v for n, v in self.variables[comp].items()
                     if fnmatch.fnmatchcase(n, pattern)]
            return found, None if found else f"the pattern matches no variable of {comp}"
        v = self.variables[comp].get(pattern)
        return ([v], None) if v else ([], f"{comp} has no variable {pattern!r} (see its "
                                          "modelDescription.xml)")

    def settable(self, key: str) -> tuple[object, str | None]:
        """The settable parameter ``Component.variable`` (no glob), or a problem text."""
        if any(ch in key for ch in "*?["):
            return None, "a glob is allowed only in [parameters] and [signals]"
        found, problem = self.matches(key)
        if problem:
            return None, problem
        v = found[0]
        if v.causality != "parameter" or v.variability == "constant":
            return None, f"{key} is a {v.variability} {v.causality}, not a settable parameter"
        return v, None

    def nominal(self, comp: str, v):
        """The value the variant's parameter sets bind, else the FMU's start value."""
        value = self.system.components[comp].parameters.get(v.name, v.start)
        return float(value) if v.type == "Real" else value

    @staticmethod
    def unit(v) -> str:
        return v.unit or getattr(v.declaredType, "unit", "") or ""


TYPE_CHECKS = {"Real": is_finite, "Boolean": lambda x: isinstance(x, bool),
               "Integer": lambda x: isinstance(x, int) and not isinstance(x, bool),
               "Enumeration": lambda x: isinstance(x, int) and not isinstance(x, bool),
               "String": lambda x: isinstance(x, str)}


def _values(section: tuple, values: dict, sys_: _System, problems: list[str]) -> dict:
    """``[fixed]`` or one design: each key a settable parameter, each value of its type."""
    out = {}
    for key, value in values.items():
        v, problem = sys_.settable(key)
        where = location(section + (key,))
        if problem:
            problems.append(f"{where}: {problem}")
        elif not TYPE_CHECKS.get(v.type, lambda x: True)(value):
            problems.append(f"{where} = {value!r}: {key} is a {v.type}")
        else:
            out[key] = float(value) if v.type == "Real" else value
    return out


def _spec(key: str, raw: SpecTable, sys_: _System, problems: list[str]) -> Spec | None:
    where = location(("parameters", key))
    found, problem = sys_.matches(key)
    if problem:
        problems.append(f"{where}: {problem}")
        return None
    comp = key.partition(".")[0]
    names, nominal, units = [], [], set()
    for v in found:
        _, problem = sys_.settable(f"{comp}.{v.name}")
        if problem:
            problems.append(f"{where}: {problem}")
            return None
        if v.type != "Real":
            problems.append(f"{where}: {comp}.{v.name} is a {v.type}; only Real parameters can "
                            "vary (put others under [fixed] or in a design)")
            return None
        names.append(f"{comp}.{v.name}")
        nominal.append(sys_.nominal(comp, v))
        units.add(sys_.unit(v))
    given = raw.model_fields_set
    shorthand = [k for k in ("range", "relative", "offset") if k in given]
    if len(shorthand) > 1:
        problems.append(f"{where}: give only one of range, relative, offset (got "
                        f"{', '.join(shorthand)})")
        return None
    implied = {"relative": "relative", "offset": "offset"}.get(shorthand[0] if shorthand else "")
    if raw.scale and implied and raw.scale != implied:
        problems.append(f"{where}: {implied} = [...] contradicts scale = {raw.scale!r}")
        return None
    scale = raw.scale or implied or "absolute"
    dist = raw.distribution or ("grid" if "values" in given else "uniform")
    if scale == "relative" and all(n == 0 for n in nominal):
        problems.append(f"{where}: nominal value is 0, a relative variation would change "
                        "nothing; use range or offset")
        return None
    takes = {"uniform": {"range", "relative", "offset"},
             "log-uniform": {"range", "relative", "offset"},
             "normal": {"mean", "std", "clip"}, "grid": {"values"}}[dist]
    unused = sorted(given - takes - {"distribution", "scale"})
    for k in unused:
        problems.append(f"{where}.{k}: not used by distribution {dist!r} (it takes "
                        f"{', '.join(sorted(takes))})")
    args: dict = {}
    if dist in ("uniform", "log-uniform"):
        if not shorthand:
            problems.append(f"{where}: distribution {dist!r} needs range, relative or offset "
                            "= [low, high]")
            return None
        low, high = getattr(raw, shorthand[0])
        if dist == "log-uniform" and low <= 0:
            problems.append(f"{where}.{shorthand[0]} = {[low, high]!r}: log-uniform needs "
                            "low > 0")
            return None
        args.update(low=low, high=high)
    elif dist == "normal":
        mean = raw.mean if raw.mean is not None else {"relative": 1.0, "offset": 0.0}.get(scale)
        if mean is None:
            problems.append(f"{where}.mean: missing (an absolute normal draw needs a mean)")
        if raw.std is None:
            problems.append(f"{where}.std: missing (a normal draw needs std > 0)")
        if mean is None or raw.std is None:
            return None
        args.update(mean=mean, std=raw.std, clip=raw.clip)
    else:
        if raw.values is None:
            problems.append(f"{where}.values: missing (a grid needs its values)")
            return None
        args["values"] = raw.values
    if unused:
        return None
    return Spec(key, tuple(names), tuple(nominal), units.pop() if len(units) == 1 else "",
                dist, scale, **args)


def _signal(name: str, text: str, sys_: _System, problems: list[str]) -> Signal | None:
    """``"A.p"`` or ``"A.p - B.q"`` (globs; a difference pairs the columns by the part the
    wildcards match, e.g. ``x`` of ``Trajectory.q_des.x - Plant.q.x``)."""
    where = f"{location(('signals', name))} = {text!r}"
    sides = [s.strip() for s in text.split(" - ")]
    if len(sides) > 2 or not all(sides):
        problems.append(f"{where}: must be 'Component.output' or 'Component.output - "
                        "Component.output' (globs allowed, e.g. 'Plant.q.*')")
        return None
    columns = []
    for side in sides:
        found, problem = sys_.matches(side)
        bad = [v.name for v in found if v.causality != "output"]
        if problem or bad:
            problems.append(f"{where}: {side}: {problem or f'{bad[0]} is not an output'}")
            return None
        comp, _, pattern = side.partition(".")
        head = re.split(r"[*?\[]", pattern)[0]
        tail = re.split(r"[*?\]]", pattern)[-1] if pattern != head else ""
        columns.append({(v.name[len(head):len(v.name) - len(tail)] if pattern != head
                         else v.name.rpartition(".")[2]): (f"{comp}.{v.name}", sys_.unit(v))
                        for v in found})
    plus = columns[0]
    if len(columns) == 2:
        minus = columns[1]
        if set(plus) != set(minus):
            problems.append(f"{where}: the two sides do not pair up ({', '.join(sorted(plus))} "
                            f"against {', '.join(sorted(minus))})")
            return None
        units = {s: plus[s][1] for s in plus if plus[s][1] != minus[s][1]}
        if units:
            s = next(iter(units))
            problems.append(f"{where}: {plus[s][0]} is in {plus[s][1]!r} but {minus[s][0]} in "
                            f"{minus[s][1]!r}")
            return None
    suffixes = tuple(plus)
    return Signal(name, suffixes, tuple(plus[s][0] for s in suffixes),
                  tuple(columns[1][s][0] for s in suffixes) if len(columns) == 2 else (),
                  tuple(plus[s][1] for s in suffixes))


def _metric(name: str, raw: MetricTable, signals: dict, problems: list[str]) -> Metric | None:
    where = location(("metrics", name))
    function = FUNCTIONS.get(raw.function)
    if function is None:
        problems.append(f"{where}.function = {raw.function!r}: must be one of "
                        f"{', '.join(FUNCTIONS)}")
        return None
    if raw.signal not in signals:
        problems.append(f"{where}.signal = {raw.signal!r}: not among [signals] "
                        f"({', '.join(signals) or 'none defined'})")
        return None
    options = {k: getattr(raw, k) for k in ("window", "cutoff") if getattr(raw, k) is not None}
    unused = sorted(set(options) - set(function.options))
    for k in unused:
        problems.append(f"{where}.{k}: not used by function {raw.function!r} (it takes "
                        f"{', '.join(function.options) or 'no options'})")
    return None if unused else Metric(name, raw.function, signals[raw.signal], options)


def load(path: Path | str, ssp: Path | str | None = None) -> Campaign:
    """Read and validate a campaign file (``ssp`` overrides ``campaign.ssp``) against the SSP's
    components and FMU model descriptions; raise CampaignError listing every problem."""
    from cosim.ssd import SystemDescriptionError, read_system_description
    path = Path(path)
    problems: list[str] = []
    f = read_file(path, problems)
    c = f.campaign
    ssp_path = Path(ssp) if ssp is not None else path.parent / c.ssp if c.ssp else None
    if ssp_path is None:
        raise CampaignError(problems + ["campaign.ssp: missing (path of the .ssp, relative to "
                                        "the campaign file; or pass --ssp)"], path)
    try:
        sys_ = _System(read_system_description(ssp_path, c.variant))
    except SystemDescriptionError as exc:
        raise CampaignError(problems + [f"campaign.ssp / campaign.variant: {p}"
                                        for p in exc.problems], path) from None
    except Exception as exc:  # noqa: BLE001 - a corrupt archive or FMU, named with its path
        raise CampaignError(problems + [f"campaign.ssp = {str(ssp_path)!r}: cannot read: "
                                        f"{type(exc).__name__}: {exc}"], path) from None
    exp = sys_.system.experiment
    stop, step = c.stop or exp.stop_time, c.step or exp.step_size
    for key, v in (("stop", stop), ("step", step)):
        if v is None:
            problems.append(f"campaign.{key}: missing (the SSD has no default)")
    if stop and step and (abs(stop / step - round(stop / step)) > 1e-6
                          or round(stop / step) < 2):
        problems.append(f"campaign.stop = {stop!r}: must be a whole number (>= 2) of steps of "
                        f"campaign.step = {step!r}")

    specs = [s for s in (_spec(k, v, sys_, problems) for k, v in f.parameters.items()) if s]
    varied: dict[str, str] = {}
    for s in specs:
        for n in s.names:
            if n in varied:
                problems.append(f"{location(('parameters', s.key))}: {n} is already varied by "
                                f"{location(('parameters', varied[n]))}")
            varied[n] = s.key
    samples = c.samples
    if samples is None and specs and any(s.distribution != "grid" for s in specs):
        problems.append("campaign.samples: missing (number of random draws)")
    fixed = _values(("fixed",), f.fixed, sys_, problems)
    designs = {}
    for name, values in (f.designs if f.designs is not None else {"base": {}}).items():
        if not ARM_NAME.match(name) or len(name) > 64:
            problems.append(f"{location(('designs', name))}: a design's name must be letters, "
                            "digits, '_', '.' "
                            "or '+' (at most 64)")
        designs[name] = _values(("designs", name), values, sys_, problems)
    if not designs:
        problems.append("designs: empty (leave [designs] out for one design without overrides)")
    for name, values in designs.items():
        for key in values:
            other = (location(("parameters", varied[key])) if key in varied
                     else "[fixed]" if key in fixed else None)
            if other:
                problems.append(f"{location(('designs', name, key))}: also set by {other}")
    for key in fixed.keys() & varied.keys():
        problems.append(f"{location(('fixed', key))}: also varied by "
                        f"{location(('parameters', varied[key]))}")

    signals = {n: s for n, s in ((n, _signal(n, t, sys_, problems))
                                 for n, t in f.signals.items()) if s}
    metrics = [m for m in (_metric(n, v, signals, problems) for n, v in f.metrics.items()) if m]
    if not f.metrics:
        problems.append("metrics: none (define [signals] and [metrics], or use a preset)")
    columns = [col for m in metrics for col in m.columns]
    r = f.results
    worst_by = r.worst_by if r.worst_by is not None else columns[:1]
    scatter = r.scatter if r.scatter is not None else worst_by
    for key, v in (("worst_by", worst_by), ("scatter", scatter)):
        bad = [x for x in v if x not in columns]
        if bad and columns:
            problems.append(f"results.{key} = {v!r}: {bad!r} not among the metric columns "
                            f"(e.g. {', '.join(columns[:3])}, ...)")
    for i, (a, b) in enumerate(r.compare):
        if a not in designs or b not in designs or a == b:
            problems.append(f"results.compare[{i}] = {[a, b]!r}: must be two different designs "
                            f"among {', '.join(designs)}")
    grid_points = math.prod(len(s.values) for s in specs if s.distribution == "grid")
    runs = grid_points * (samples or 1) * max(len(designs), 1)
    if runs > MAX_RUNS:
        problems.append(f"campaign: {grid_points} grid point(s) x {samples or 1} draw(s) x "
                        f"{len(designs)} design(s) = {runs:.3g} runs, more than the {MAX_RUNS:.0e} "
                        "a campaign may hold (its sample table and results must fit in memory): "
                        "split it, or sample instead of a full grid")
    if problems:
        raise CampaignError(problems, path)
    return Campaign(path=path, name=c.name or path.stem, ssp=ssp_path.resolve(),
                    variant=c.variant, seed=c.seed, samples=samples or 1, stop=float(stop),
                    step=float(step), designs=designs, specs=tuple(specs), metrics=tuple(metrics),
                    fixed=fixed, timeout=c.timeout, worst_by=tuple(worst_by),
                    worst_count=r.worst_count, scatter=tuple(scatter),
                    compare=tuple((a, b) for a, b in r.compare))
