"""Drawing the samples of a campaign and turning them into exact parameter values.

All samples are drawn before anything runs, from ``numpy.random.default_rng(seed)``: sample id =
row of the sample table, so the same file always gives the same samples.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .errors import CampaignError

DISTRIBUTIONS = ("uniform", "log-uniform", "normal", "grid")
SCALES = ("absolute", "relative", "offset")


@dataclass(frozen=True)
class Spec:
    """One ``[parameters]`` entry: which FMU parameters (``names``, the key may be a glob) get
    ``value = draw`` (absolute), ``nominal * draw`` (relative) or ``nominal + draw`` (offset).
    ``low``/``high`` bound a (log-)uniform draw, ``mean``/``std``/``clip`` a normal one,
    ``values`` are a grid's points; all in the unit of the drawn number (``unit`` for absolute
    and offset scales, 1 for relative)."""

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


def draw_samples(campaign):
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


def overrides(campaign, drawn: dict, design: str) -> dict:
    """Exact parameter values ``{"Component.variable": value}`` of one run: the ``[fixed]``
    values, the sampled ones and the design's."""
    out = dict(campaign.fixed)
    for s in campaign.specs:
        out.update(s.apply(float(drawn[s.key])))
    out.update(campaign.designs[design])
    return out


def sample_overrides(campaign, sample: int, design: str) -> dict:
    """``overrides`` of sample id ``sample`` in design ``design``; CampaignError if either is not
    the campaign's."""
    table = draw_samples(campaign)
    problems = []
    if not 0 <= sample < len(table):
        problems.append(f"sample {sample}: the campaign has samples 0..{len(table) - 1}")
    if design not in campaign.designs:
        problems.append(f"design {design!r}: the campaign's designs are {', '.join(campaign.designs)}")
    if problems:
        raise CampaignError(problems)
    return overrides(campaign, table.iloc[sample].to_dict(), design)
