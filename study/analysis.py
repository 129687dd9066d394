"""The per-case numbers of the study, from recorded runs: ITAE, steady state, chattering, s.

A run enters as ``Signals`` (time and the error, actuation and sliding-surface arrays), so the
same analysis applies to a co-simulation CSV (``signals_from_columns``) and to the monolithic
loop (``signals_from_simulation``). ``analyse`` returns plain numpy arrays per case; what they
mean for the paper's claims is worked out in ``study.facts``.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from spacerobot.config import COORDINATES

from . import measures, verdicts

#: End of the manoeuvre (s): a second horizon for the ITAE, from the same runs.
ITAE_20 = 20.0
#: Cut-off (Hz) of the high-frequency share of the actuation (chattering).
HF_CUTOFF = 10.0
#: "s has reached 0": |s_i| at or below this fraction of |s_i(0)| (the first time it is).
REACH_TOL = 1e-3


class Signals(NamedTuple):
    """One recorded run: time t (N,) in s; error e = q_des - q, actuation u and sliding
    surfaces s, each (N, 9) (paper order; m or rad, N or N m, m/s or rad/s)."""

    t: np.ndarray
    e: np.ndarray
    u: np.ndarray
    s: np.ndarray


def signals_from_columns(data: dict) -> Signals:
    """Signals of a co-simulation result ``{column: array}`` (``cosim.recorder.read_csv``)."""
    s = np.column_stack([data[f"Controller.s.{c}"] for c in COORDINATES])
    return Signals(data["time"], measures.tracking_error(data), measures.control(data), s)


def signals_from_simulation(result: dict) -> Signals:
    """Signals of a monolithic run (``spacerobot.simulation.simulate``)."""
    return Signals(result["time"], result["q_des"] - result["q"], result["u"], result["s"])


def sliding_summary(t, s) -> dict[str, np.ndarray]:
    """Per coordinate: ``s0`` = |s(0)|, ``max_over_start`` = max_t |s| / |s(0)|, ``rise`` = the
    largest one-sample increase of |s| (units of s), ``reach`` = first t (s) with
    |s| <= REACH_TOL |s(0)| (NaN if never)."""
    a = np.abs(np.asarray(s, dtype=float))
    s0 = np.maximum(a[0], 1e-300)
    below = a <= REACH_TOL * a[0]
    reach = np.where(below.any(axis=0), np.asarray(t)[np.argmax(below, axis=0)], np.nan)
    rise = np.max(np.diff(a, axis=0), axis=0, initial=0.0)
    return {"s0": a[0], "max_over_start": a.max(axis=0) / s0, "rise": rise, "reach": reach}


def analyse(runs: dict[str, Signals], window: float) -> dict:
    """All the per-case numbers of the report from the runs ``{case: Signals}``; ``window``
    (s) is the steady-state window, the last ``window`` seconds."""
    res = {"itae": {}, "itae20": {}, "peak": {}, "tv": {}, "hf": {}, "deviation": {},
           "settled": {}, "sliding": {}, "bounds": {}, "surfaces": {}}
    for case, (t, e, u, s) in runs.items():
        res["itae"][case] = measures.itae(t, e)
        res["itae20"][case] = measures.itae(t, e, ITAE_20) if t[-1] >= ITAE_20 else None
        res["peak"][case] = measures.steady_state_peak(t, u, window)
        res["tv"][case] = measures.total_variation_rate(t, u)
        res["hf"][case] = measures.high_frequency_share(t, u, HF_CUTOFF)
        res["deviation"][case] = 0.0 - e[0]  # q(0) - q_des(0), and no -0
        # max |e_i| over the steady-state window relative to |e_i(0)|: < 1 means convergence
        res["settled"][case] = np.max(np.abs(e[measures.window(t, window)]), axis=0) / np.maximum(
            np.abs(e[0]), 1e-300)
        res["sliding"][case] = sliding_summary(t, s)
        # the verdicts of Fig. 8 and 9 on this run (the figures compute them the same way)
        res["bounds"][case] = verdicts.actuation_bounds(t, u, window)
        res["surfaces"][case] = verdicts.sliding_convergence(t, s, window)
    t = next(iter(runs.values())).t
    res.update(stop=float(t[-1]), step=float(t[1] - t[0]), n=len(t), window=min(window, t[-1]))
    return res
