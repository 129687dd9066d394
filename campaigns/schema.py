"""The campaign file (TOML): its shape, checked with pydantic, and its checks against the SSP.

``load(path)`` reads the file, merges the preset it names (``campaign.preset``), checks the
shape (types, ranges, unknown keys: pydantic models below), then every name against the SSP's
components and the FMUs' model descriptions (settable parameters, recordable outputs, units),
and returns a ``Campaign``. Every problem is collected and raised at once in one
``CampaignError``, one line each naming the key, the value and the rule:
``parameters.'Plant.base.mass'.relative = [1.2, 0.8]: low must be < high``.
Format: docs/campaigns.md.
"""
from __future__ import annotations

import dataclasses
import fnmatch
import importlib
import math
import re
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PlainValidator, ValidationError

from .errors import CampaignError
from .metrics import FUNCTIONS, Metric, Signal
from .sampling import DISTRIBUTIONS, SCALES, Spec

DEFAULT_TIMEOUT = 600.0  # s of wall time per run: generous for the example's ~2-10 s runs
ARM_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+]*\Z")  # used in file and column names
PRESET_SECTIONS = ("arms", "fixed", "signals", "metrics", "results")


# -- the file's shape ----------------------------------------------------------------------
def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _pair(v):
    if not (isinstance(v, list) and len(v) == 2 and all(map(_finite, v))):
        raise ValueError("must be [low, high], two finite numbers")
    if not v[0] < v[1]:
        raise ValueError("low must be < high")
    return float(v[0]), float(v[1])


def _grid(v):
    if not (isinstance(v, list) and v and all(map(_finite, v))):
        raise ValueError("a grid needs a non-empty list of finite numbers")
    if len(set(v)) != len(v):
        raise ValueError("repeated grid values")
    return tuple(map(float, v))


def _scalar(v):
    if isinstance(v, (bool, int, str)) or _finite(v):
        return v
    raise ValueError("must be a boolean, an integer, a finite number or a string")


Pair = Annotated[tuple[float, float], PlainValidator(_pair)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Values = dict[str, Annotated[Any, PlainValidator(_scalar)]]  # {"Component.variable": value}


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class CampaignTable(_Table):
    name: str | None = None
    ssp: str | None = None          # path of the .ssp, relative to the campaign file
    variant: str | None = None      # SSD variant inside the .ssp
    preset: str | None = None       # "module:ATTRIBUTE", a dict of sections (PRESET_SECTIONS)
    seed: Annotated[int, Field(ge=0)] = 0
    samples: Annotated[int, Field(ge=1)] | None = None
    stop: Positive | None = None    # s
    step: Positive | None = None    # s
    timeout: Positive = DEFAULT_TIMEOUT  # s of wall time per run


class SpecTable(_Table):
    distribution: Literal[DISTRIBUTIONS] | None = None
    scale: Literal[SCALES] | None = None
    range: Pair | None = None
    relative: Pair | None = None
    offset: Pair | None = None
    mean: Annotated[float, Field(allow_inf_nan=False)] | None = None
    std: Positive | None = None
    clip: Pair | None = None
    values: Annotated[tuple[float, ...], PlainValidator(_grid)] | None = None


class MetricTable(_Table):
    function: str
    signal: str
    window: Positive | None = None  # s
    cutoff: Positive | None = None  # Hz


class ResultsTable(_Table):
    worst_by: list[str] | None = None
    worst_count: Annotated[int, Field(ge=1)] = 5
    scatter: list[str] | None = None
    compare: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = []


class CampaignFile(_Table):
    campaign: CampaignTable = CampaignTable()
    arms: dict[str, Values] | None = None
    parameters: dict[str, SpecTable] = {}
    fixed: Values = {}
    signals: dict[str, str] = {}
    metrics: dict[str, MetricTable] = {}
    results: ResultsTable = ResultsTable()


def _where(loc) -> str:
    """``('parameters', 'Plant.base.mass', 'relative')`` -> ``parameters.'Plant.base.mass'.relative``."""
    out = str(loc[0]) if loc else "(file)"
    for p in loc[1:]:
        out += f"[{p}]" if isinstance(p, int) else f".{p}" if str(p).isidentifier() else f".{p!r}"
    return out


def _unwrap(tp):
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            tp = next(a for a in typing.get_args(tp) if a is not type(None))
        else:
            return tp


def _allowed(loc) -> list[str]:
    """The keys the table at ``loc`` allows (for the message on an unknown key)."""
    node = CampaignFile
    for p in loc:
        node = _unwrap(node)
        if typing.get_origin(node) is dict:
            node = typing.get_args(node)[1]
        elif isinstance(node, type) and issubclass(node, BaseModel) and p in node.model_fields:
            node = node.model_fields[p].annotation
        else:
            return []
    node = _unwrap(node)
    return sorted(node.model_fields) if isinstance(node, type) and issubclass(node, BaseModel) \
        else []


RULES = {
    "greater_than": lambda e: f"must be > {e['ctx']['gt']}",
    "greater_than_equal": lambda e: f"must be >= {e['ctx']['ge']}",
    "int_type": lambda e: "must be an integer",
    "float_type": lambda e: "must be a number",
    "finite_number": lambda e: "must be a finite number",
    "string_type": lambda e: "must be a string",
    "list_type": lambda e: "must be a list",
    "dict_type": lambda e: "must be a table",
    "model_type": lambda e: "must be a table",
    "literal_error": lambda e: f"must be one of {e['ctx']['expected']}",
    "value_error": lambda e: str(e["ctx"]["error"]),
}


def shape_problems(error: ValidationError) -> list[str]:
    """One line per pydantic error: where, value, rule."""
    problems = []
    for e in error.errors():
        where = _where(e["loc"])
        if e["type"] == "missing":
            problems.append(f"{where}: missing")
        elif e["type"] == "extra_forbidden":
            what = "section" if len(e["loc"]) == 1 else "key"
            problems.append(f"{where}: unknown {what} (allowed: "
                            f"{', '.join(_allowed(e['loc'][:-1]))})")
        else:
            rule = RULES.get(e["type"], lambda e: e["msg"])(e)
            problems.append(f"{where} = {e['input']!r}: {rule}")
    return problems


def _preset(raw: dict, problems: list[str]) -> dict:
    """``raw`` with the preset's sections under the file's (the file's entries win)."""
    name = raw.get("campaign", {}).get("preset") if isinstance(raw.get("campaign"), dict) \
        else None
    if not isinstance(name, str):
        return raw  # absent, or a type error that the shape check reports
    where = f"campaign.preset = {name!r}"
    module, _, attribute = name.partition(":")
    if not module or not attribute:
        problems.append(f"{where}: must be 'module:ATTRIBUTE' (e.g. 'study.campaign:FSMC_VS_SMC')")
        return raw
    try:
        preset = getattr(importlib.import_module(module), attribute)
    except ImportError as exc:
        problems.append(f"{where}: cannot import {module}: {exc}")
        return raw
    except AttributeError:
        problems.append(f"{where}: module {module} has no {attribute}")
        return raw
    if not isinstance(preset, dict) or not set(preset) <= set(PRESET_SECTIONS):
        problems.append(f"{where}: must be a dict with sections among {', '.join(PRESET_SECTIONS)}")
        return raw
    merged = dict(raw)
    for section, entries in preset.items():
        own = raw.get(section, {})
        if isinstance(own, dict):
            merged[section] = {**entries, **own}
    return merged


def _shape(raw: dict, problems: list[str]) -> CampaignFile:
    """The file as pydantic models. Entries with shape problems are reported and left out
    (then the rest is checked against the SSP too, so that every problem is reported at once)."""
    while True:
        try:
            return CampaignFile.model_validate(raw)
        except ValidationError as exc:
            problems += shape_problems(exc)
            raw = {k: dict(v) if isinstance(v, dict) else v for k, v in raw.items()}
            for e in exc.errors():
                section, *rest = e["loc"]
                if rest and isinstance(raw.get(section), dict):
                    raw[section].pop(rest[0], None)
                else:
                    raw.pop(section, None)


# -- the validated campaign -----------------------------------------------------------------
@dataclass(frozen=True)
class Campaign:
    """A validated campaign file. ``arms``: ``{name: {"Component.variable": value}}``, every
    sample is run once per arm; ``stop``, ``step`` and ``timeout`` in s."""

    path: Path
    name: str
    ssp: Path
    variant: str | None
    seed: int
    samples: int
    stop: float
    step: float
    arms: dict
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
        return int(np.prod([len(s.values) for s in self.grid])) * self.samples

    def metric_columns(self) -> list[str]:
        return [c for m in self.metrics for c in m.columns]

    def metric_units(self) -> dict[str, str]:
        return {c: u for m in self.metrics for c, u in zip(m.columns, m.units)}

    def fingerprint(self, ssp_sha256: str) -> dict:
        """What makes two runs' rows comparable (a resumed campaign must match it)."""
        return {"seed": self.seed, "samples": self.samples, "arms": self.arms,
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


TYPE_CHECKS = {"Real": _finite, "Boolean": lambda x: isinstance(x, bool),
               "Integer": lambda x: isinstance(x, int) and not isinstance(x, bool),
               "Enumeration": lambda x: isinstance(x, int) and not isinstance(x, bool),
               "String": lambda x: isinstance(x, str)}


def _values(section: tuple, values: dict, sys_: _System, problems: list[str]) -> dict:
    """``[fixed]`` or one arm: each key a settable parameter, each value of its type."""
    out = {}
    for key, value in values.items():
        v, problem = sys_.settable(key)
        where = _where(section + (key,))
        if problem:
            problems.append(f"{where}: {problem}")
        elif not TYPE_CHECKS.get(v.type, lambda x: True)(value):
            problems.append(f"{where} = {value!r}: {key} is a {v.type}")
        else:
            out[key] = float(value) if v.type == "Real" else value
    return out


def _spec(key: str, raw: SpecTable, sys_: _System, problems: list[str]) -> Spec | None:
    where = _where(("parameters", key))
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
                            "vary (put others under [fixed] or in an arm)")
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
    where = f"{_where(('signals', name))} = {text!r}"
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
    where = _where(("metrics", name))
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


def _read(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CampaignError([f"{path}: no such campaign file"]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CampaignError([f"{path}: cannot read: {exc}"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError([f"{path}: not valid TOML: {exc}"]) from None


def load(path: Path | str, ssp: Path | str | None = None) -> Campaign:
    """Read and validate a campaign file (``ssp`` overrides ``campaign.ssp``) against the SSP's
    components and FMU model descriptions; raise CampaignError listing every problem."""
    from cosim.ssd import SystemDescriptionError, read_system_description
    path = Path(path)
    problems: list[str] = []
    f = _shape(_preset(_read(path), problems), problems)
    c = f.campaign
    ssp_path = Path(ssp) if ssp is not None else path.parent / c.ssp if c.ssp else None
    if ssp_path is None:
        raise CampaignError(["campaign.ssp: missing (path of the .ssp, relative to the campaign "
                             "file; or pass --ssp)"], path)
    try:
        sys_ = _System(read_system_description(ssp_path, c.variant))
    except SystemDescriptionError as exc:
        raise CampaignError([f"campaign.ssp / campaign.variant: {p}" for p in exc.problems],
                            path) from None
    except Exception as exc:  # noqa: BLE001 - a corrupt archive or FMU, named with its path
        raise CampaignError([f"campaign.ssp = {str(ssp_path)!r}: cannot read: "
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
                problems.append(f"{_where(('parameters', s.key))}: {n} is already varied by "
                                f"{_where(('parameters', varied[n]))}")
            varied[n] = s.key
    samples = c.samples
    if samples is None and specs and any(s.distribution != "grid" for s in specs):
        problems.append("campaign.samples: missing (number of random draws)")
    fixed = _values(("fixed",), f.fixed, sys_, problems)
    arms = {}
    for name, values in (f.arms if f.arms is not None else {"base": {}}).items():
        if not ARM_NAME.match(name) or len(name) > 64:
            problems.append(f"{_where(('arms', name))}: an arm's name must be letters, digits, '_', '.' "
                            "or '+' (at most 64)")
        arms[name] = _values(("arms", name), values, sys_, problems)
    if not arms:
        problems.append("arms: empty (leave [arms] out for one arm without overrides)")
    for name, values in arms.items():
        for key in values:
            other = (_where(("parameters", varied[key])) if key in varied
                     else "[fixed]" if key in fixed else None)
            if other:
                problems.append(f"{_where(('arms', name, key))}: also set by {other}")
    for key in fixed.keys() & varied.keys():
        problems.append(f"{_where(('fixed', key))}: also varied by "
                        f"{_where(('parameters', varied[key]))}")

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
        if a not in arms or b not in arms or a == b:
            problems.append(f"results.compare[{i}] = {[a, b]!r}: must be two different arms "
                            f"among {', '.join(arms)}")
    if problems:
        raise CampaignError(problems, path)
    return Campaign(path=path, name=c.name or path.stem, ssp=ssp_path.resolve(),
                    variant=c.variant, seed=c.seed, samples=samples or 1, stop=float(stop),
                    step=float(step), arms=arms, specs=tuple(specs), metrics=tuple(metrics),
                    fixed=fixed, timeout=c.timeout, worst_by=tuple(worst_by),
                    worst_count=r.worst_count, scatter=tuple(scatter),
                    compare=tuple((a, b) for a, b in r.compare))
