"""Metrics of one recorded run: signals over recorded columns, functions registered by name.

A campaign names *signals* over the recorded outputs (``"Controller.u.*"``, or the difference
``"Trajectory.q_des.* - Plant.q.*"`` paired column by column) and *metrics*, each a registered
function applied to one signal: metric ``itae`` = function ``itae`` of signal ``e`` gives one
column per signal column, ``itae.x``, ``itae.y``, ... Nothing here knows a model: names and units
come from the FMUs' model descriptions (``campaigns.definition``); the functions are ``FUNCTIONS``.

The functions take plain arrays (time in s, shape (N,); signal shape (N,) or (N, k), sampled at
the communication points) and return one number per column. ``itae``, ``window``,
``total_variation_rate`` and ``high_frequency_share`` are also the study's (``study.measures``
imports them from here).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np


# -- the measures ---------------------------------------------------------------------------
def itae(t, e, horizon: float | None = None) -> np.ndarray:
    """Integral of time times absolute error, int_t0^T t |e(t)| dt, trapezoid rule.

    ``t`` has shape (N,), ``e`` shape (N,) or (N, k): one integral per column (unit of e times
    s²). With ``horizon`` only the samples with t <= horizon (+ a rounding tolerance) are used.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    if horizon is not None:
        keep = t <= horizon + 1e-9 * max(1.0, abs(horizon))
        t, e = t[keep], e[keep]
    if t.ndim != 1 or len(t) < 2 or e.shape[0] != len(t):
        raise ValueError(f"itae: need >= 2 samples and matching lengths, got t {t.shape}, "
                         f"e {e.shape}")
    weight = t.reshape((-1,) + (1,) * (e.ndim - 1))
    return np.trapezoid(weight * np.abs(e), t, axis=0)


def window(t, last: float) -> np.ndarray:
    """Boolean mask of the samples in the last ``last`` seconds, [T - last, T]."""
    t = np.asarray(t)
    return t >= t[-1] - last - 1e-9


def _last(t, x, last: float | None):
    t, x = np.asarray(t), np.asarray(x, dtype=float)
    if last is None:
        return t, x
    mask = window(t, last)
    return t[mask], x[mask]


def total_variation_rate(t, u, last: float | None = None) -> np.ndarray:
    """Total variation per second, sum |u_{n+1} - u_n| / duration, per column (unit of u / s),
    over the last ``last`` seconds (default: the whole run).

    A smooth signal of amplitude A and frequency f gives about 4 A f; a sign-switching one of
    amplitude A flipping every step h gives 2 A / h.
    """
    t, u = _last(t, u, last)
    return np.sum(np.abs(np.diff(u, axis=0)), axis=0) / (t[-1] - t[0])


def high_frequency_share(t, u, cutoff: float = 10.0, last: float | None = None) -> np.ndarray:
    """Share of the signal's power (mean removed) above ``cutoff`` Hz, per column, in [0, 1].

    One-sided periodogram of the (uniformly sampled) signal with a Hann window; 0 for a signal
    that is constant over the window.
    """
    t, u = _last(t, u, last)
    if u.ndim == 1:
        u = u[:, None]
    h = float(np.median(np.diff(t)))
    x = (u - u.mean(axis=0)) * np.hanning(len(t))[:, None]
    power = np.abs(np.fft.rfft(x, axis=0)) ** 2
    freq = np.fft.rfftfreq(len(t), h)
    total = power[1:].sum(axis=0)
    high = power[freq > cutoff].sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(total > 0, high / total, 0.0)
    return share


# -- the registry ---------------------------------------------------------------------------
def _times(unit: str, factor: str) -> str:
    return f"{unit}·{factor}" if unit and unit != "1" else factor


@dataclass(frozen=True)
class Function:
    """A metric function: ``compute(t, x, **options)`` -> one number per column of x.

    ``unit(u)`` is the unit of the result for a signal in unit u; ``options`` the keyword
    arguments a campaign may give (``window`` in s, ``cutoff`` in Hz)."""

    name: str
    compute: Callable[..., np.ndarray]
    unit: Callable[[str], str]
    options: tuple[str, ...] = ()
    description: str = ""


def _peak(t, x, window=None):
    return np.max(np.abs(_last(t, x, window)[1]), axis=0)


def _rms(t, x, window=None):
    return np.sqrt(np.mean(_last(t, x, window)[1] ** 2, axis=0))


#: The functions a campaign file may name. A new one is added here (not from outside): the
#: worker processes import this module, and nothing else, to compute a run's metrics.
FUNCTIONS: dict[str, Function] = {f.name: f for f in (
    Function("itae", lambda t, x: itae(t, x), lambda u: _times(u, "s²"), (),
             "∫ t |x| dt over the whole run (trapezoid)"),
    Function("final_abs", lambda t, x: np.abs(np.asarray(x, dtype=float)[-1]), lambda u: u,
             (), "|x(T)|, the absolute value at the last sample"),
    Function("peak_abs", _peak, lambda u: u, ("window",), "max |x| over the window"),
    Function("rms", _rms, lambda u: u, ("window",), "root mean square of x over the window"),
    Function("total_variation_rate", lambda t, x, window=None: total_variation_rate(t, x, window),
             lambda u: f"{u or '1'}/s", ("window",),
             "sum |x[n+1] - x[n]| / duration over the window (chattering)"),
    Function("high_frequency_share",
             lambda t, x, window=None, cutoff=10.0: high_frequency_share(t, x, cutoff, window),
             lambda u: "1", ("window", "cutoff"),
             "share of the power of x above cutoff Hz over the window (chattering)"),
)}


# -- signals and metrics of a campaign ------------------------------------------------------
@dataclass(frozen=True)
class Signal:
    """A named signal, one column per ``suffix``: ``plus[i]`` (minus ``minus[i]`` if given),
    recorded ``Component.variable`` names; ``units[i]`` from the model description."""

    name: str
    suffixes: tuple[str, ...]
    plus: tuple[str, ...]
    minus: tuple[str, ...] = ()
    units: tuple[str, ...] = ()

    @property
    def record(self) -> list[str]:
        """The recorded outputs this signal needs."""
        return list(self.plus + self.minus)

    def evaluate(self, data: dict) -> np.ndarray:
        """Shape (N, k) from a run's ``{"Component.variable": array}``."""
        if self.minus:
            return np.column_stack([data[a] - data[b] for a, b in zip(self.plus, self.minus)])
        return np.column_stack([data[a] for a in self.plus])


@dataclass(frozen=True)
class Metric:
    """Metric ``name`` = ``function`` of ``signal`` with ``options``: columns ``name.<suffix>``."""

    name: str
    function: str
    signal: Signal
    options: dict = field(default_factory=dict)

    @property
    def columns(self) -> list[str]:
        return [f"{self.name}.{s}" for s in self.signal.suffixes]

    @property
    def units(self) -> list[str]:
        unit = FUNCTIONS[self.function].unit
        return [unit(u) for u in self.signal.units]


def record(metrics) -> list[str]:
    """The outputs to record for ``metrics`` (each once, first-use order)."""
    return list(dict.fromkeys(c for m in metrics for c in m.signal.record))


def compute_metrics(data: dict, metrics) -> dict[str, float]:
    """Metric columns ``{"itae.x": ..., "peak_u.tau1": ...}`` of one recorded run."""
    t = data["time"]
    signals: dict[str, np.ndarray] = {}
    out = {}
    for m in metrics:
        if m.signal.name not in signals:
            signals[m.signal.name] = m.signal.evaluate(data)
        values = FUNCTIONS[m.function].compute(t, signals[m.signal.name], **m.options)
        out.update({c: float(v) for c, v in zip(m.columns, values)})
    return out
