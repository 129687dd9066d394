"""The campaign file's shape (TOML), checked with pydantic: tables, keys, types, ranges.

``read_file(path, problems)`` reads the TOML, merges the preset it names (``campaign.preset``)
and returns the file as the models below. Every shape problem is appended to ``problems``, one
line naming the key, the value and the rule (``campaign.seed = -1: must be >= 0``,
``campaign.horizon: unknown key (allowed: ...)``); the entries at fault are left out so that
``campaigns.definition`` can check the rest against the SSP and report everything at once.
Format: docs/campaigns.md.
"""
from __future__ import annotations

import importlib
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PlainValidator, ValidationError

from .errors import CampaignError
from .sampling import DISTRIBUTIONS, SCALES

DEFAULT_TIMEOUT = 600.0  # s of wall time per run: generous for the example's ~2-10 s runs
PRESET_SECTIONS = ("designs", "fixed", "signals", "metrics", "results")


def is_finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _pair(v):
    if not (isinstance(v, list) and len(v) == 2 and all(map(is_finite, v))):
        raise ValueError("must be [low, high], two finite numbers")
    if not v[0] < v[1]:
        raise ValueError("low must be < high")
    return float(v[0]), float(v[1])


def _grid(v):
    if not (isinstance(v, list) and v and all(map(is_finite, v))):
        raise ValueError("a grid needs a non-empty list of finite numbers")
    if len(set(v)) != len(v):
        raise ValueError("repeated grid values")
    return tuple(map(float, v))


def _scalar(v):
    if isinstance(v, (bool, int, str)) or is_finite(v):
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
    designs: dict[str, Values] | None = None
    parameters: dict[str, SpecTable] = {}
    fixed: Values = {}
    signals: dict[str, str] = {}
    metrics: dict[str, MetricTable] = {}
    results: ResultsTable = ResultsTable()


def location(loc) -> str:
    """``('parameters', 'Plant.base.mass', 'relative')`` ->
    ``parameters.'Plant.base.mass'.relative``."""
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
        where = location(e["loc"])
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


#: The entry-point group of the presets a campaign file may name (pyproject.toml).
PRESET_GROUP = "space_robot_fmi.campaign_presets"


def known_presets() -> dict[str, str]:
    """``{name: "module:ATTRIBUTE"}`` of the registered presets (entry points of PRESET_GROUP)."""
    from importlib.metadata import entry_points
    return {e.name: e.value for e in entry_points(group=PRESET_GROUP)}


def _preset(raw: dict, problems: list[str]) -> dict:
    """``raw`` with the preset's sections under the file's (the file's entries win). A preset
    is a registered name or its ``module:ATTRIBUTE``; anything else is refused before any
    import (a data file must not make this process import arbitrary modules)."""
    name = raw.get("campaign", {}).get("preset") if isinstance(raw.get("campaign"), dict) \
        else None
    if not isinstance(name, str):
        return raw  # absent, or a type error that the shape check reports
    where = f"campaign.preset = {name!r}"
    known = known_presets()
    target = known.get(name, name if name in known.values() else None)
    if target is None:
        listed = ", ".join(f"{k} ({v})" for k, v in known.items()) or "none registered"
        problems.append(f"{where}: not a registered preset (known: {listed}); presets are "
                        f"entry points of {PRESET_GROUP}")
        return raw
    module, _, attribute = target.partition(":")
    try:
        preset = getattr(importlib.import_module(module), attribute)
    except AttributeError:
        problems.append(f"{where}: module {module} has no {attribute}")
        return raw
    except Exception as exc:  # noqa: BLE001 - not found, or failing on import: one line
        problems.append(f"{where}: cannot import {module}: {type(exc).__name__}: {exc}")
        return raw
    if not isinstance(preset, dict) or not set(preset) <= set(PRESET_SECTIONS):
        problems.append(f"{where}: must be a dict with sections among "
                        f"{', '.join(PRESET_SECTIONS)}")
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
    for _ in range(100):  # each pass removes at least one entry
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
    raise CampaignError(problems)


#: Old spellings of sections still read (a campaign's alternatives were called "arms").
SECTION_ALIASES = {"arms": "designs"}


def _aliased(raw: dict, problems: list[str]) -> dict:
    """``raw`` with old section names under their current name (both given: a problem)."""
    out = dict(raw)
    for old, new in SECTION_ALIASES.items():
        if old in out:
            if new in out:
                problems.append(f"{old}: the old name of [{new}]; give one of them, not both")
            out.setdefault(new, out.pop(old))
    return out


def _read(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CampaignError([f"{path}: no such campaign file"]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CampaignError([f"{path}: cannot read: {exc}"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError([f"{path}: not valid TOML: {exc}"]) from None


def read_file(path: Path, problems: list[str]) -> CampaignFile:
    """The campaign file at ``path`` with its preset merged in, as ``CampaignFile``; raise
    CampaignError if it cannot be read or is not TOML."""
    return _shape(_preset(_aliased(_read(path), problems), problems), problems)
