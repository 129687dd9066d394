"""Robustness campaigns: many co-simulations of one SSP with sampled parameter values.

    python -m campaigns check  campaigns/examples/fsmc-vs-smc.toml
    python -m campaigns run    campaigns/examples/fsmc-vs-smc.toml --out results/campaign
                                    [--ssp build/SpaceRobot.ssp] [--jobs N]
                                    [--scheduler tcp://host:8786 | --scheduler local]
    python -m campaigns rerun  campaigns/examples/fsmc-vs-smc.toml 7 [--mode SMC] [--print] [--csv f.csv]
    python -m campaigns analyse campaigns/examples/fsmc-vs-smc.toml --out results/campaign

A campaign (TOML, format in docs/campaigns.md) names the parameters that vary, their
distributions or grids, a seed, the controller modes to compare and the metrics. Every sample is
drawn up front from ``numpy.random.default_rng(seed)``; sample id = row index of that table, so
the same file always gives the same samples. Each (sample, mode) is an independent co-simulation
of the same ``.ssp`` variant with the values applied by ``cosim.ssd.with_parameters``, run in a
local process pool or on a Dask distributed cluster. Every finished run is stored at once as its
own Parquet file ``rows/s<id>-<mode>.parquet`` (written to a temporary name, fsynced, renamed),
so killing the campaign at any instant loses at most the runs in flight; ``run`` again resumes
and computes only the missing rows. At the end: ``results.parquet`` / ``results.csv`` (all
rows), ``summary.csv`` (statistics per metric, FSMC against SMC), ``worst.csv`` (worst samples
with their exact parameter values) and PNG plots.
"""
from __future__ import annotations

import argparse
import dataclasses
import fnmatch
import hashlib
import itertools
import json
import math
import os
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacerobot.config import CHANNEL_UNITS, CHANNELS, COORDINATE_UNITS, COORDINATES
from spacerobot.control import MODES

from cosim.recorder import atomic_write_text
from cosim.ssd import ProblemsError
from study import metrics as M

DISTRIBUTIONS = ("uniform", "log-uniform", "normal", "grid")
SCALES = ("absolute", "relative", "offset")
METRICS = ("itae", "final_error", "peak_u", "rms_u", "tv_u", "hf_u")
#: (column suffixes, unit per suffix, description) of every metric family.
METRIC_INFO = {
    "itae": (COORDINATES, tuple(f"{u}·s²" for u in COORDINATE_UNITS),
             "ITAE ∫ t |e| dt over [0, T]"),
    "final_error": (COORDINATES, COORDINATE_UNITS, "final tracking error |e(T)|"),
    "peak_u": (CHANNELS, CHANNEL_UNITS, "peak actuation max |u|"),
    "rms_u": (CHANNELS, CHANNEL_UNITS, "RMS actuation"),
    "tv_u": (CHANNELS, tuple(f"{u}/s" for u in CHANNEL_UNITS),
             "chattering: total variation of u per second"),
    "hf_u": (CHANNELS, ("1",) * len(CHANNELS), "chattering: share of power of u above cutoff"),
}
RECORD = ([f"Plant.q.{c}" for c in COORDINATES] + [f"Trajectory.q_des.{c}" for c in COORDINATES]
          + [f"Controller.u.{c}" for c in CHANNELS])
TOP_KEYS = {"campaign", "parameters", "fixed", "metrics", "results"}
CAMPAIGN_KEYS = {"name", "ssp", "variant", "seed", "samples", "modes", "stop", "step"}
SPEC_KEYS = {"distribution", "scale", "range", "relative", "offset", "mean", "std", "values",
             "clip"}
METRICS_KEYS = {"compute", "window", "cutoff"}
RESULTS_KEYS = {"worst_by", "worst_count", "scatter"}


class CampaignError(ProblemsError):
    """Problems in a campaign file, each naming its key."""

    heading = "invalid campaign"


# -- the campaign description -------------------------------------------------------------
@dataclass(frozen=True)
class Spec:
    """One ``[parameters]`` entry: which FMU parameters (``names``, the key may be a glob) get
    ``value = draw`` (absolute), ``nominal * draw`` (relative) or ``nominal + draw`` (offset)."""

    key: str
    names: tuple[str, ...]
    nominal: tuple[float, ...]
    unit: str
    distribution: str = "uniform"
    scale: str = "absolute"
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    values: tuple[float, ...] = ()
    clip: tuple[float, float] | None = None

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws (random distributions only)."""
        if self.distribution == "uniform":
            return rng.uniform(self.low, self.high, n)
        if self.distribution == "log-uniform":
            return np.exp(rng.uniform(math.log(self.low), math.log(self.high), n))
        x = rng.normal(self.mean, self.std, n)
        return x if self.clip is None else np.clip(x, *self.clip)

    def apply(self, drawn: float) -> dict[str, float]:
        """Parameter values ``{"Component.variable": value}`` for one drawn number."""
        op = {"absolute": lambda nom: drawn, "relative": lambda nom: nom * drawn,
              "offset": lambda nom: nom + drawn}[self.scale]
        return {n: float(op(nom)) for n, nom in zip(self.names, self.nominal)}

    @property
    def label(self) -> str:
        """Axis label of the drawn quantity, with its unit."""
        if self.scale == "relative":
            return f"{self.key} / nominal [1]"
        if self.scale == "offset":
            return f"{self.key} − nominal [{self.unit or '1'}]"
        return f"{self.key} [{self.unit or '1'}]"


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file."""

    path: Path
    name: str
    ssp: Path
    variant: str | None
    seed: int
    samples: int
    modes: tuple[str, ...]
    stop: float
    step: float
    specs: tuple[Spec, ...]
    fixed: dict = field(default_factory=dict)
    compute: tuple[str, ...] = METRICS
    window: float | None = None
    cutoff: float = 10.0
    worst_by: tuple[str, ...] = ()
    worst_count: int = 5
    scatter: tuple[str, ...] = ()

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
        return [f"{m}.{c}" for m in self.compute for c in METRIC_INFO[m][0]]

    def fingerprint(self, ssp_sha256: str) -> dict:
        """What makes two runs' rows comparable (a resumed campaign must match it)."""
        return {"seed": self.seed, "samples": self.samples, "modes": list(self.modes),
                "stop": self.stop, "step": self.step, "variant": self.variant,
                "specs": [dataclasses.asdict(s) for s in self.specs],
                "fixed": self.fixed, "compute": list(self.compute), "window": self.window,
                "cutoff": self.cutoff, "ssp_sha256": ssp_sha256}


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _pair(value, where: str, problems: list[str]) -> tuple[float, float] | None:
    if (not isinstance(value, list) or len(value) != 2 or not all(map(_number, value))):
        problems.append(f"{where} = {value!r}: must be [low, high], two finite numbers")
        return None
    lo, hi = map(float, value)
    if not lo < hi:
        problems.append(f"{where} = {value!r}: low must be < high")
        return None
    return lo, hi


def _model_variables(system) -> dict[str, dict]:
    """``{component: {variable name: fmpy ScalarVariable}}`` from the FMUs' model descriptions."""
    from fmpy import read_model_description
    return {name: {v.name: v for v in read_model_description(str(comp.source),
                                                             validate=False).modelVariables}
            for name, comp in system.components.items()}


def _settable(system, variables, key: str) -> tuple[str, object] | str:
    """The variable behind ``Component.variable`` or a problem text."""
    comp, _, var = key.partition(".")
    if comp not in system.components:
        return f"no component {comp!r} in the system (it has {', '.join(system.components)})"
    v = variables[comp].get(var)
    if v is None:
        return f"{comp} has no variable {var!r} (see its modelDescription.xml)"
    if v.causality != "parameter" or v.variability == "constant":
        return f"{key} is a {v.variability} {v.causality}, not a settable parameter"
    return comp, v


def _nominal(system, comp: str, v) -> float | str | bool:
    value = system.components[comp].parameters.get(v.name, v.start)
    if v.type == "Real":
        return float(value)
    if v.type == "Boolean":
        return value if isinstance(value, bool) else str(value).lower() in ("true", "1")
    return value


def _spec(key: str, raw, system, variables, problems: list[str]) -> Spec | None:
    where = f"parameters.{key!r}"
    if not isinstance(raw, dict):
        problems.append(f"{where}: must be a table such as {{relative = [0.8, 1.2]}}")
        return None
    for k in raw.keys() - SPEC_KEYS:
        problems.append(f"{where}.{k}: unknown key (allowed: {', '.join(sorted(SPEC_KEYS))})")
    if "." not in key:
        problems.append(f"{where}: must be Component.variable (a glob like Controller.G.* "
                        "is allowed)")
        return None
    comp, _, pattern = key.partition(".")
    if comp not in system.components:
        problems.append(f"{where}: no component {comp!r} in the system "
                        f"(it has {', '.join(system.components)})")
        return None
    if any(ch in pattern for ch in "*?["):
        names = [f"{comp}.{n}" for n in variables[comp] if fnmatch.fnmatchcase(n, pattern)]
        if not names:
            problems.append(f"{where}: the pattern matches no variable of {comp}")
            return None
    else:
        names = [key]
    nominal, units = [], set()
    for name in names:
        found = _settable(system, variables, name)
        if isinstance(found, str):
            problems.append(f"{where}: {found}")
            return None
        c, v = found
        if v.type != "Real":
            problems.append(f"{where}: {name} is a {v.type}; only Real parameters can vary "
                            "(put others under [fixed]; the mode under campaign.modes)")
            return None
        nominal.append(_nominal(system, c, v))
        units.add(v.unit or getattr(v.declaredType, "unit", "") or "")
    if key == "Controller.mode":
        problems.append(f"{where}: the mode is not a parameter to sample; use campaign.modes")
        return None
    shorthand = [k for k in ("range", "relative", "offset") if k in raw]
    if len(shorthand) > 1:
        problems.append(f"{where}: give only one of range, relative, offset (got "
                        f"{', '.join(shorthand)})")
        return None
    scale = raw.get("scale", {"relative": "relative", "offset": "offset"}.get(
        shorthand[0] if shorthand else "", "absolute"))
    if scale not in SCALES:
        problems.append(f"{where}.scale = {scale!r}: must be one of {', '.join(SCALES)}")
        return None
    if shorthand and shorthand[0] != "range" and "scale" in raw and raw["scale"] != shorthand[0]:
        problems.append(f"{where}: {shorthand[0]} = [...] contradicts scale = {raw['scale']!r}")
        return None
    dist = raw.get("distribution", "grid" if "values" in raw else "uniform")
    if dist not in DISTRIBUTIONS:
        problems.append(f"{where}.distribution = {dist!r}: must be one of "
                        f"{', '.join(DISTRIBUTIONS)}")
        return None
    if scale == "relative" and all(n == 0 for n in nominal):
        problems.append(f"{where}: nominal value is 0, a relative variation would change "
                        "nothing; use range or offset")
        return None
    args: dict = {}
    allowed = {"uniform": {"range", "relative", "offset"}, "log-uniform": {"range", "relative",
                                                                           "offset"},
               "normal": {"mean", "std", "clip"}, "grid": {"values"}}[dist]
    for k in (raw.keys() & SPEC_KEYS) - allowed - {"distribution", "scale"}:
        problems.append(f"{where}.{k}: not used by distribution {dist!r} "
                        f"(it takes {', '.join(sorted(allowed))})")
    if dist in ("uniform", "log-uniform"):
        if not shorthand:
            problems.append(f"{where}: distribution {dist!r} needs range, relative or offset "
                            "= [low, high]")
            return None
        pair = _pair(raw[shorthand[0]], f"{where}.{shorthand[0]}", problems)
        if pair is None:
            return None
        if dist == "log-uniform" and pair[0] <= 0:
            problems.append(f"{where}.{shorthand[0]} = {raw[shorthand[0]]!r}: log-uniform needs "
                            "low > 0")
            return None
        args.update(low=pair[0], high=pair[1])
    elif dist == "normal":
        mean = raw.get("mean", {"relative": 1.0, "offset": 0.0}.get(scale))
        std = raw.get("std")
        bad = len(problems)
        if not _number(mean):
            problems.append(f"{where}.mean = {mean!r}: normal needs a finite mean")
        if not _number(std) or std <= 0:
            problems.append(f"{where}.std = {std!r}: normal needs a finite std > 0")
        if len(problems) > bad:
            return None
        args.update(mean=float(mean), std=float(std))
        if "clip" in raw:
            pair = _pair(raw["clip"], f"{where}.clip", problems)
            if pair is None:
                return None
            args["clip"] = pair
    else:
        values = raw.get("values")
        if (not isinstance(values, list) or not values or not all(map(_number, values))):
            problems.append(f"{where}.values = {values!r}: a grid needs a non-empty list of "
                            "finite numbers")
            return None
        if len(set(values)) != len(values):
            problems.append(f"{where}.values = {values!r}: repeated grid values")
            return None
        args["values"] = tuple(map(float, values))
    return Spec(key, tuple(names), tuple(nominal), units.pop() if len(units) == 1 else "",
                dist, scale, **args)


def load(path: Path | str, ssp: Path | str | None = None) -> Campaign:
    """Read and validate a campaign file against the SSP's components and FMU model
    descriptions; raise CampaignError listing every problem (each names its key)."""
    from cosim.ssd import SystemDescriptionError, read_system_description
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CampaignError([f"{path}: no such campaign file"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError([f"{path}: not valid TOML: {exc}"]) from None
    problems: list[str] = []
    for k in raw.keys() - TOP_KEYS:
        problems.append(f"{k}: unknown section (allowed: {', '.join(sorted(TOP_KEYS))})")
    for section in TOP_KEYS & raw.keys():
        if not isinstance(raw[section], dict):
            problems.append(f"{section}: must be a table [{section}]")
    if problems:
        raise CampaignError(problems)
    c = raw.get("campaign", {})
    for k in c.keys() - CAMPAIGN_KEYS:
        problems.append(f"campaign.{k}: unknown key (allowed: {', '.join(sorted(CAMPAIGN_KEYS))})")
    ssp_path = Path(ssp) if ssp is not None else (
        path.parent / c["ssp"] if "ssp" in c else None)
    if ssp_path is None:
        problems.append("campaign.ssp: missing (path of the .ssp, relative to the campaign file; "
                        "or pass --ssp)")
        raise CampaignError(problems)
    variant = c.get("variant")
    if variant is not None and not isinstance(variant, str):
        problems.append(f"campaign.variant = {variant!r}: must be a string")
        variant = None
    try:
        system = read_system_description(ssp_path, variant)
    except SystemDescriptionError as exc:
        raise CampaignError(problems + [f"campaign.ssp / campaign.variant: {p}"
                                        for p in exc.problems]) from None
    variables = _model_variables(system)

    def integer(key, default, low):
        v = c.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            problems.append(f"campaign.{key} = {v!r}: must be an integer >= {low}")
            return default
        return v

    seed = integer("seed", 0, 0)
    modes = c.get("modes", list(MODES))
    if (not isinstance(modes, list) or not modes or len(set(modes)) != len(modes)
            or any(m not in MODES for m in modes)):
        problems.append(f"campaign.modes = {modes!r}: must be a non-empty list of distinct "
                        f"modes among {', '.join(MODES)}")
        modes = list(MODES)
    stop = c.get("stop", system.experiment.stop_time)
    step = c.get("step", system.experiment.step_size)
    for key, v in (("stop", stop), ("step", step)):
        if not _number(v) or v <= 0:
            problems.append(f"campaign.{key} = {v!r}: must be a number of seconds > 0")
    if _number(stop) and _number(step) and stop > 0 and step > 0:
        if abs(stop / step - round(stop / step)) > 1e-6 or round(stop / step) < 2:
            problems.append(f"campaign.stop = {stop!r}: must be a whole number (>= 2) of steps "
                            f"of campaign.step = {step!r}")
    params = raw.get("parameters", {})
    specs = [s for s in (_spec(k, v, system, variables, problems) for k, v in params.items())
             if s is not None]
    seen: dict[str, str] = {}
    for s in specs:
        for n in s.names:
            if n in seen:
                problems.append(f"parameters.{s.key!r}: {n} is already varied by "
                                f"parameters.{seen[n]!r}")
            seen[n] = s.key
    has_random = any(s.distribution != "grid" for s in specs)
    samples = integer("samples", 1 if not has_random else None, 1) if (
        "samples" in c or not has_random) else None
    if samples is None:
        problems.append("campaign.samples: missing (number of random draws)")
        samples = 1
    fixed = {}
    for key, value in raw.get("fixed", {}).items():
        found = _settable(system, variables, key)
        if isinstance(found, str):
            problems.append(f"fixed.{key!r}: {found}")
            continue
        comp, v = found
        if key == "Controller.mode":
            problems.append("fixed.'Controller.mode': the mode comes from campaign.modes")
        elif key in seen:
            problems.append(f"fixed.{key!r}: also varied by parameters.{seen[key]!r}")
        want = {"Real": _number, "Boolean": lambda x: isinstance(x, bool),
                "Integer": lambda x: isinstance(x, int) and not isinstance(x, bool),
                "String": lambda x: isinstance(x, str)}.get(v.type, lambda x: True)
        if not want(value):
            problems.append(f"fixed.{key!r} = {value!r}: {key} is a {v.type}")
            continue
        fixed[key] = float(value) if v.type == "Real" else value
    m = raw.get("metrics", {})
    for k in m.keys() - METRICS_KEYS:
        problems.append(f"metrics.{k}: unknown key (allowed: {', '.join(sorted(METRICS_KEYS))})")
    compute = m.get("compute", list(METRICS))
    if not isinstance(compute, list) or not compute or any(x not in METRICS for x in compute):
        problems.append(f"metrics.compute = {compute!r}: must be a non-empty list among "
                        f"{', '.join(METRICS)}")
        compute = list(METRICS)
    window = m.get("window")
    if window is not None and (not _number(window) or window <= 0):
        problems.append(f"metrics.window = {window!r}: must be a number of seconds > 0")
        window = None
    cutoff = m.get("cutoff", 10.0)
    if not _number(cutoff) or cutoff <= 0:
        problems.append(f"metrics.cutoff = {cutoff!r}: must be a frequency in Hz > 0")
        cutoff = 10.0
    columns = [f"{f}.{x}" for f in compute for x in METRIC_INFO[f][0]]
    r = raw.get("results", {})
    for k in r.keys() - RESULTS_KEYS:
        problems.append(f"results.{k}: unknown key (allowed: {', '.join(sorted(RESULTS_KEYS))})")
    worst_by = r.get("worst_by", columns[:1])
    scatter = r.get("scatter", worst_by)
    for key, v in (("worst_by", worst_by), ("scatter", scatter)):
        if not isinstance(v, list) or any(x not in columns for x in v):
            bad = [x for x in v if x not in columns] if isinstance(v, list) else v
            problems.append(f"results.{key} = {v!r}: {bad!r} not among the computed metric "
                            f"columns (e.g. {', '.join(columns[:3])}, ...)")
    worst_count = r.get("worst_count", 5)
    if isinstance(worst_count, bool) or not isinstance(worst_count, int) or worst_count < 1:
        problems.append(f"results.worst_count = {worst_count!r}: must be an integer >= 1")
    if problems:
        raise CampaignError(problems)
    return Campaign(path=path, name=str(c.get("name", path.stem)), ssp=ssp_path.resolve(),
                    variant=variant, seed=seed, samples=samples, modes=tuple(modes),
                    stop=float(stop), step=float(step), specs=tuple(specs), fixed=fixed,
                    compute=tuple(compute), window=None if window is None else float(window),
                    cutoff=float(cutoff), worst_by=tuple(worst_by), worst_count=worst_count,
                    scatter=tuple(scatter))


# -- samples ------------------------------------------------------------------------------
def draw_samples(campaign: Campaign):
    """The sample table (pandas DataFrame): ``sample`` (id = index) and one column per
    ``[parameters]`` key holding the drawn number (a value, factor or offset, by its scale).

    The random parameters are drawn first, in file order, ``campaign.samples`` values each from
    ``default_rng(seed)``; the grid is crossed with them (every grid point sees the same random
    draws: common random numbers), sample = grid_index * samples + draw_index."""
    import pandas as pd
    rng = np.random.default_rng(campaign.seed)
    draws = {s.key: s.draw(rng, campaign.samples) for s in campaign.random}
    grid = list(itertools.product(*(s.values for s in campaign.grid)))
    rows = []
    for point in grid:
        for i in range(campaign.samples):
            row = {s.key: float(v) for s, v in zip(campaign.grid, point)}
            row.update({k: float(v[i]) for k, v in draws.items()})
            rows.append(row)
    table = pd.DataFrame(rows, columns=[s.key for s in campaign.specs])
    table.insert(0, "sample", np.arange(len(table), dtype=np.int64))
    return table


def overrides(campaign: Campaign, drawn: dict, mode: str) -> dict:
    """Exact parameter values ``{"Component.variable": value}`` of one run: the ``[fixed]``
    values, the sampled ones and ``Controller.mode``."""
    out = dict(campaign.fixed)
    for s in campaign.specs:
        out.update(s.apply(float(drawn[s.key])))
    out["Controller.mode"] = mode
    return out


def sample_overrides(campaign: Campaign, sample: int, mode: str) -> dict:
    table = draw_samples(campaign)
    if not 0 <= sample < len(table):
        raise CampaignError([f"sample {sample}: the campaign has samples 0..{len(table) - 1}"])
    return overrides(campaign, table.iloc[sample].to_dict(), mode)


# -- one run (executes in a worker process) ------------------------------------------------
_SYSTEMS: dict = {}


def _system(ssp, variant):
    """The parsed base system, cached per worker process. ``ssp`` is a path, or the bytes of
    the .ssp (shipped to Dask workers that may not share our file system)."""
    from cosim.ssd import read_system_description
    if isinstance(ssp, bytes):
        digest = hashlib.sha256(ssp).hexdigest()
        key = (digest, variant)
        if key not in _SYSTEMS:
            local = Path(tempfile.gettempdir()) / f"cosim-campaign-{digest[:16]}.ssp"
            if not local.exists():
                tmp = local.with_name(f"{local.name}.{os.getpid()}.tmp")
                tmp.write_bytes(ssp)
                os.replace(tmp, local)
            _SYSTEMS[key] = read_system_description(local, variant)
        return _SYSTEMS[key]
    key = (str(ssp), variant)
    if key not in _SYSTEMS:
        _SYSTEMS[key] = read_system_description(ssp, variant)
    return _SYSTEMS[key]


def compute_metrics(data: dict, compute, window: float | None, cutoff: float) -> dict:
    """Metric columns ``{"itae.x": ..., "peak_u.tau1": ...}`` of one recorded run."""
    t, e, u = data["time"], M.tracking_error(data), M.control(data)
    mask = M.window(t, window) if window is not None else np.ones(len(t), bool)
    values = {
        "itae": lambda: M.itae(t, e),
        "final_error": lambda: np.abs(e[-1]),
        "peak_u": lambda: np.max(np.abs(u[mask]), axis=0),
        "rms_u": lambda: np.sqrt(np.mean(u[mask] ** 2, axis=0)),
        "tv_u": lambda: M.total_variation_rate(t, u, window),
        "hf_u": lambda: M.high_frequency_share(t, u, cutoff, window),
    }
    out = {}
    for family in compute:
        out.update({f"{family}.{c}": float(v)
                    for c, v in zip(METRIC_INFO[family][0], values[family]())})
    return out


def run_one(ssp, variant, params: dict, stop: float, step: float, compute, window, cutoff,
            record: list[str] | None = None) -> dict:
    """One co-simulation with ``params`` applied; returns ``status``, ``error``, ``wall`` and
    the metric columns (NaN if it failed)."""
    from cosim.algorithm import CoSimulation
    from cosim.recorder import MemoryRecorder
    from cosim.ssd import with_parameters
    tic = time.perf_counter()
    try:
        sim = CoSimulation(with_parameters(_system(ssp, variant), params),
                           record=record or RECORD)
        data = sim.run(stop=stop, step=step, start=0.0, recorder=MemoryRecorder()).result()
        row = {"status": "ok", "error": "", **compute_metrics(data, compute, window, cutoff)}
        if record:
            row["data"] = data
    except Exception as exc:  # noqa: BLE001 - a failed sample is a result, not a crash
        row = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"[:4000]}
    row["wall"] = time.perf_counter() - tic
    return row


# -- storage ------------------------------------------------------------------------------
def row_path(out: Path, sample: int, mode: str) -> Path:
    return out / "rows" / f"s{sample:06d}-{mode}.parquet"


def write_row(out: Path, row: dict) -> Path:
    """Store one finished run atomically: temporary file, fsync, rename, fsync the folder."""
    import pandas as pd
    path = row_path(out, row["sample"], row["mode"])
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pd.DataFrame([row]).to_parquet(tmp, index=False)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    return path


def finished_rows(out: Path) -> dict[tuple[int, str], Path]:
    """``{(sample, mode): path}`` of the stored rows; removes leftover temporary files."""
    rows = out / "rows"
    for tmp in rows.glob(".*.tmp"):
        tmp.unlink(missing_ok=True)
    done = {}
    for p in rows.glob("s*.parquet"):
        sample, _, mode = p.stem[1:].partition("-")
        done[(int(sample), mode)] = p
    return done


def read_rows(out: Path):
    """All stored rows as one DataFrame sorted by sample and mode."""
    import pandas as pd
    paths = sorted(finished_rows(out).values())
    if not paths:
        return pd.DataFrame(columns=["sample", "mode", "status"])
    table = pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True)
    return table.sort_values(["sample", "mode"], kind="stable").reset_index(drop=True)


def _prepare(campaign: Campaign, out: Path, if_changed: str = "refuse"):
    """Create ``out``, check or write the manifest, write samples.csv; return the samples.
    If ``out`` holds another campaign (or rows of another .ssp): ``if_changed="refuse"`` raises,
    ``"restart"`` discards those rows and starts over."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "rows").mkdir(exist_ok=True)
    sha = hashlib.sha256(campaign.ssp.read_bytes()).hexdigest()
    manifest = {"name": campaign.name, "campaign_file": str(campaign.path),
                "ssp": str(campaign.ssp), "fingerprint": campaign.fingerprint(sha)}
    mpath = out / "manifest.json"
    if mpath.exists():
        old = json.loads(mpath.read_text())["fingerprint"]
        new = json.loads(json.dumps(manifest["fingerprint"]))
        diff = sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
        if diff and if_changed != "restart":
            raise CampaignError([f"{out} holds rows of a different campaign (differs in: "
                                 f"{', '.join(diff)}); use another --out, delete that folder, "
                                 "or pass --if-changed restart"])
        if diff:
            for row in (out / "rows").glob("*.parquet"):
                row.unlink()
            mpath.unlink()
    if not mpath.exists():
        atomic_write_text(mpath, json.dumps(manifest, indent=2) + "\n")
    samples = draw_samples(campaign)
    atomic_write_text(out / "samples.csv", samples.to_csv(index=False))
    return samples


# -- execution ----------------------------------------------------------------------------
def _tasks(campaign: Campaign, samples, done) -> list[tuple[int, str, dict, dict]]:
    tasks = []
    for drawn in samples.to_dict("records"):
        sample = int(drawn.pop("sample"))
        for mode in campaign.modes:
            if (sample, mode) not in done:
                tasks.append((sample, mode, drawn, overrides(campaign, drawn, mode)))
    return tasks


def _complete(out: Path, task, result: dict) -> None:
    sample, mode, drawn, _ = task
    write_row(out, {"sample": sample, "mode": mode, **drawn, **result})


def _run_local(campaign, out, tasks, jobs, bar) -> None:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    args = (campaign.variant,)
    with ProcessPoolExecutor(max_workers=jobs,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(run_one, str(campaign.ssp), *args, t[3], campaign.stop,
                               campaign.step, campaign.compute, campaign.window,
                               campaign.cutoff): t for t in tasks}
        try:
            for fut in as_completed(futures):
                _complete(out, futures[fut], fut.result())
                bar.update(1)
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def _run_dask(campaign, out, tasks, scheduler, jobs, bar) -> None:
    from dask.distributed import Client, LocalCluster, as_completed
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True)
        scheduler = cluster.scheduler_address
    client = Client(scheduler)
    try:
        ssp = client.scatter(campaign.ssp.read_bytes(), broadcast=True)
        futures = {client.submit(run_one, ssp, campaign.variant, t[3], campaign.stop,
                                 campaign.step, campaign.compute, campaign.window,
                                 campaign.cutoff, pure=False, retries=1): t for t in tasks}
        try:
            for fut in as_completed(futures):
                _complete(out, futures[fut], fut.result())
                bar.update(1)
        except BaseException:
            client.cancel(list(futures))
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run(campaign: Campaign, out: Path | str, scheduler: str | None = None,
        jobs: int | None = None, progress: bool = True, retry_failed: bool = False,
        analyse_results: bool = True, if_changed: str = "refuse") -> dict:
    """Run (or resume) a campaign into ``out``; returns counts and throughput. One runner per
    folder at a time (an flock on ``out/.lock``). ``if_changed``: see ``_prepare``."""
    import fcntl
    out = Path(out)
    jobs = jobs or os.cpu_count() or 1
    out.mkdir(parents=True, exist_ok=True)
    lock = open(out / ".lock", "w")  # released by the OS however this process ends
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        raise CampaignError([f"{out}: another campaign runner is using this folder"]) from None
    try:
        return _run_locked(campaign, out, scheduler, jobs, progress, retry_failed,
                           analyse_results, if_changed)
    finally:
        lock.close()


def _run_locked(campaign, out, scheduler, jobs, progress, retry_failed, analyse_results,
                if_changed):
    from tqdm import tqdm
    samples = _prepare(campaign, out, if_changed)
    done = finished_rows(out)
    if retry_failed and done:
        table = read_rows(out)
        for r in table[table["status"] != "ok"].itertuples():
            done.pop((int(r.sample), r.mode)).unlink()
    tasks = _tasks(campaign, samples, done)
    total = len(samples) * len(campaign.modes)
    where = scheduler or f"local pool of {jobs}"
    print(f"campaign {campaign.name}: {len(samples)} samples x {len(campaign.modes)} modes = "
          f"{total} runs, {total - len(tasks)} already done, {len(tasks)} to run on {where}",
          file=sys.stderr)
    tic = time.perf_counter()
    with tqdm(total=total, initial=total - len(tasks), unit="run", disable=not progress,
              dynamic_ncols=True, desc=campaign.name) as bar:
        if tasks:
            if scheduler:
                _run_dask(campaign, out, tasks, scheduler, jobs, bar)
            else:
                _run_local(campaign, out, tasks, jobs, bar)
    wall = time.perf_counter() - tic
    stats = {"runs": total, "computed": len(tasks), "wall": wall,
             "runs_per_s": len(tasks) / wall if tasks else float("nan"),
             "samples_per_s": len(tasks) / len(campaign.modes) / wall if tasks else float("nan")}
    if tasks:
        print(f"computed {len(tasks)} runs in {wall:.1f} s: {stats['runs_per_s']:.3f} runs/s "
              f"({stats['samples_per_s']:.3f} samples/s, each sample = "
              f"{len(campaign.modes)} modes)", file=sys.stderr)
    atomic_write_text(out / "throughput.json", json.dumps({**stats, "where": where}, indent=2) + "\n")
    if analyse_results:
        analyse(campaign, out)
    return stats


# -- analysis -----------------------------------------------------------------------------
def metric_unit(column: str) -> str:
    family, _, name = column.partition(".")
    names, units, _ = METRIC_INFO[family]
    return units[names.index(name)]


def summarize(campaign: Campaign, table):
    """summary.csv: per metric column and mode, n, mean, std, min, p5, p25, p50, p75, p95,
    max; with FSMC and SMC, the ratio of means and the share of samples where FSMC < SMC."""
    import pandas as pd
    ok = table[table["status"] == "ok"]
    rows = []
    for col in campaign.metric_columns():
        row = {"metric": col, "unit": metric_unit(col)}
        for mode in campaign.modes:
            x = ok.loc[ok["mode"] == mode, col].to_numpy(float)
            stats = {"n": len(x)}
            if len(x):
                q = np.percentile(x, [5, 25, 50, 75, 95])
                stats.update(mean=x.mean(), std=x.std(ddof=1) if len(x) > 1 else 0.0,
                             min=x.min(), p5=q[0], p25=q[1], p50=q[2], p75=q[3], p95=q[4],
                             max=x.max())
            row.update({f"{mode}_{k}": v for k, v in stats.items()})
        if {"FSMC", "SMC"} <= set(campaign.modes):
            pair = ok.pivot(index="sample", columns="mode", values=col).dropna()
            if len(pair):
                f, s = pair["FSMC"].to_numpy(), pair["SMC"].to_numpy()
                row["FSMC/SMC_mean"] = f.mean() / s.mean() if s.mean() else float("nan")
                row["FSMC_lower_share"] = float(np.mean(f < s))
                row["FSMC_equal_share"] = float(np.mean(f == s))
        rows.append(row)
    return pd.DataFrame(rows)


def worst(campaign: Campaign, table):
    """worst.csv: per ``worst_by`` metric and mode, the ``worst_count`` largest values, with
    the drawn values, the exact parameter dict (JSON) and the command that reruns it."""
    import pandas as pd
    ok = table[table["status"] == "ok"]
    rows = []
    for col in campaign.worst_by:
        for mode in campaign.modes:
            part = ok[ok["mode"] == mode].sort_values(col, ascending=False, kind="stable")
            for rank, r in enumerate(part.head(campaign.worst_count).to_dict("records"), 1):
                drawn = {s.key: r[s.key] for s in campaign.specs}
                rows.append({"ranked_by": col, "mode": mode, "rank": rank,
                             "sample": int(r["sample"]), "value": r[col], **drawn,
                             "parameters": json.dumps(overrides(campaign, drawn, mode)),
                             "rerun": f"python -m campaigns rerun {campaign.path} "
                                      f"{int(r['sample'])} --mode {mode}"})
    failed = table[table["status"] != "ok"]
    for r in failed.to_dict("records"):
        drawn = {s.key: r[s.key] for s in campaign.specs}
        rows.append({"ranked_by": "failed", "mode": r["mode"], "rank": 0,
                     "sample": int(r["sample"]), "value": float("nan"), **drawn,
                     "parameters": json.dumps(overrides(campaign, drawn, r["mode"])),
                     "rerun": f"python -m campaigns rerun {campaign.path} "
                              f"{int(r['sample'])} --mode {r['mode']}"})
    return pd.DataFrame(rows)


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def plots(campaign: Campaign, table, out: Path) -> list[Path]:
    """box_<metric>.png per metric family (one panel per coordinate / channel, one box per
    mode) and scatter_<parameter>.png (each ``scatter`` metric against the drawn value)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = table[table["status"] == "ok"]
    written = []
    n = ok["sample"].nunique()
    for family in campaign.compute:
        names, units, what = METRIC_INFO[family]
        fig, axes = plt.subplots(3, 3, figsize=(12, 9))
        for ax, name, unit in zip(axes.flat, names, units):
            col = f"{family}.{name}"
            data = [ok.loc[ok["mode"] == m, col].to_numpy(float) for m in campaign.modes]
            ax.boxplot(data)
            ax.set_xticks(range(1, len(data) + 1), list(campaign.modes))  # matplotlib >= 3.8
            ax.set_title(f"{name} [{unit}]")
            ax.grid(alpha=0.3)
        fig.suptitle(f"{campaign.name}: {what}, {n} samples, T = {campaign.stop:g} s")
        fig.tight_layout()
        written.append(_save(fig, out / f"box_{family}.png"))
    for spec in campaign.random + campaign.grid:
        cols = list(campaign.scatter)
        if not cols:
            break
        fig, axes = plt.subplots(1, len(cols), figsize=(4.5 * len(cols), 4), squeeze=False)
        for ax, col in zip(axes[0], cols):
            for mode in campaign.modes:
                part = ok[ok["mode"] == mode]
                ax.plot(part[spec.key], part[col], "o", ms=4, alpha=0.7, label=mode)
            ax.set_xlabel(spec.label)
            ax.set_ylabel(f"{col} [{metric_unit(col)}]")
            ax.set_title(f"{col} [{metric_unit(col)}]")
            ax.grid(alpha=0.3)
            ax.legend()
        fig.suptitle(f"{campaign.name}: metrics against {spec.label}")
        fig.tight_layout()
        safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in spec.key)
        written.append(_save(fig, out / f"scatter_{safe}.png"))
    return written


def analyse(campaign: Campaign, out: Path | str) -> dict:
    """Consolidate the rows and write results.parquet/.csv, summary.csv, worst.csv, plots."""
    out = Path(out)
    table = read_rows(out)
    expected = draw_samples(campaign).shape[0] * len(campaign.modes)
    tmp = out / f".results.{os.getpid()}.tmp.parquet"
    table.to_parquet(tmp, index=False)
    os.replace(tmp, out / "results.parquet")
    atomic_write_text(out / "results.csv", table.to_csv(index=False))
    summary = summarize(campaign, table)
    atomic_write_text(out / "summary.csv", summary.to_csv(index=False))
    atomic_write_text(out / "worst.csv", worst(campaign, table).to_csv(index=False))
    figures = plots(campaign, table, out) if (table["status"] == "ok").any() else []
    if len(table) < expected:
        print(f"warning: {len(table)} of {expected} runs stored; the summary is partial "
              "(run again to resume)", file=sys.stderr)
    n_failed = int((table["status"] != "ok").sum())
    if n_failed:
        print(f"warning: {n_failed} runs failed (listed in worst.csv as ranked_by=failed)",
              file=sys.stderr)
    return {"rows": len(table), "expected": expected, "failed": n_failed,
            "figures": [str(p) for p in figures]}


# -- command line -------------------------------------------------------------------------
def rerun(campaign: Campaign, sample: int, modes, csv: Path | None = None) -> dict:
    """Run one sample again (every mode given) and return ``{mode: metrics}``."""
    from cosim.recorder import CsvRecorder
    results = {}
    for mode in modes:
        params = sample_overrides(campaign, sample, mode)
        row = run_one(str(campaign.ssp), campaign.variant, params, campaign.stop, campaign.step,
                      campaign.compute, campaign.window, campaign.cutoff,
                      record=RECORD if csv else None)
        data = row.pop("data", None)
        if csv and data is not None:
            path = Path(csv)
            path = path.with_name(f"{path.stem}-{mode}{path.suffix}") if len(modes) > 1 else path
            rec = CsvRecorder(path)
            cols = [k for k in data if k != "time"]
            rec.open(cols, [""] * len(cols))
            for i, t in enumerate(data["time"]):
                rec.record(t, np.array([data[k][i] for k in cols]))
            rec.close({"complete": True, "sample": sample, "mode": mode})
        results[mode] = row
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m campaigns", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("check", "run", "rerun", "analyse", "samples"):
        p = sub.add_parser(name)
        p.add_argument("campaign", type=Path, help="campaign TOML file")
        p.add_argument("--ssp", type=Path, help="override campaign.ssp")
        if name in ("run", "analyse"):
            p.add_argument("--out", type=Path, default=Path("results/campaign"))
        if name == "run":
            p.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port), or "
                                               "'local' for a LocalCluster of --jobs workers")
            p.add_argument("--jobs", type=int, help="local worker processes (default: cores)")
            p.add_argument("--retry-failed", action="store_true",
                           help="recompute the stored runs whose status is not ok")
            p.add_argument("--no-progress", action="store_true")
            p.add_argument("--if-changed", choices=("refuse", "restart"), default="refuse",
                           help="when --out holds rows of another campaign or .ssp: refuse "
                                "(default) or discard them and start over")
        if name == "rerun":
            p.add_argument("sample", type=int)
            p.add_argument("--mode", action="append", choices=MODES,
                           help="mode(s) to rerun (default: the campaign's modes)")
            p.add_argument("--print", action="store_true", dest="only_print",
                           help="only print the exact parameter dict")
            p.add_argument("--csv", type=Path, help="also record the trajectories to this CSV")
    args = parser.parse_args(argv)
    try:
        campaign = load(args.campaign, args.ssp)
        if args.command == "check":
            print(f"{campaign.path}: ok, {campaign.n_samples} samples x {len(campaign.modes)} "
                  f"modes, T = {campaign.stop:g} s, h = {campaign.step:g} s")
        elif args.command == "samples":
            print(draw_samples(campaign).to_csv(index=False), end="")
        elif args.command == "run":
            run(campaign, args.out, args.scheduler, args.jobs, not args.no_progress,
                args.retry_failed, if_changed=args.if_changed)
        elif args.command == "analyse":
            print(json.dumps(analyse(campaign, args.out), indent=2))
        else:
            modes = args.mode or list(campaign.modes)
            if args.only_print:
                print(json.dumps({m: sample_overrides(campaign, args.sample, m) for m in modes},
                                 indent=2))
            else:
                print(json.dumps(rerun(campaign, args.sample, modes, args.csv), indent=2))
    except CampaignError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
