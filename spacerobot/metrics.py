"""Performance measures of a sampled signal: ITAE, steady-state peak, chattering.

All functions take plain arrays (time in s, signals sampled at the recorded communication
points), so they apply equally to a CSV of the co-simulation (``cosim.recorder.read_csv``) and to
the monolithic reference (``spacerobot.simulation.simulate``). Which columns of a run are the
tracking error or the actuation is the study's business (``study.metrics``).
"""
from __future__ import annotations

import numpy as np


def itae(t, e, horizon: float | None = None) -> np.ndarray:
    """Integral of time times absolute error, int_t0^T t |e(t)| dt, trapezoid rule.

    ``t`` has shape (N,), ``e`` shape (N,) or (N, k): one integral per column. With ``horizon``
    only the samples with t <= horizon (+ a rounding tolerance) are used.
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


def steady_state_peak(t, u, last: float = 10.0) -> np.ndarray:
    """max |u| over the last ``last`` seconds, per column."""
    return np.max(np.abs(np.asarray(u)[window(t, last)]), axis=0)


def total_variation_rate(t, u, last: float | None = None) -> np.ndarray:
    """Total variation per second, sum |u_{n+1} - u_n| / duration, per column (unit of u / s).

    A smooth signal of amplitude A and frequency f gives about 4 A f; a sign-switching one of
    amplitude A flipping every step h gives 2 A / h.
    """
    t, u = np.asarray(t), np.asarray(u)
    if last is not None:
        mask = window(t, last)
        t, u = t[mask], u[mask]
    return np.sum(np.abs(np.diff(u, axis=0)), axis=0) / (t[-1] - t[0])


def high_frequency_share(t, u, cutoff: float = 10.0, last: float | None = None) -> np.ndarray:
    """Share of the signal's power (mean removed) above ``cutoff`` Hz, per column, in [0, 1].

    One-sided periodogram of the (uniformly sampled) signal with a Hann window; 0 for a signal
    that is constant over the window.
    """
    t, u = np.asarray(t), np.asarray(u, dtype=float)
    if last is not None:
        mask = window(t, last)
        t, u = t[mask], u[mask]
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
