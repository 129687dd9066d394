"""The verdicts the figures and the report state, each computed from a run and worded by itself.

Every function takes the signals of one run (time and arrays, or the recorded columns) and
returns a plain dict: the numbers behind the verdict and, under ``"words"``, the phrase a
figure's title or a report sentence prints. A figure and the report that state the same
verdict call the same function on the same run, so they cannot disagree with each other or with
the numbers (``tests/test_figures.py`` plants runs whose verdicts flip).

Units: time in s, actuation in N or N m (``study.paper.STEADY_STATE_BOUNDS``), |s| in m/s or
rad/s.
"""
from __future__ import annotations

import numpy as np

from spacerobot.config import CHANNELS

from . import measures, paper

#: A sliding surface "stays at the origin" when max |s_i| over the steady-state window is below
#: this share of |s_i(0)| (the same threshold as the errors' "vanish", ``study.facts.VANISH``).
VANISH = 1e-2
#: The log axis of |s| (Fig. 9) starts here: smaller values are drawn at this floor.
LOG_FLOOR = 1e-12


def _f(x: float) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def actuation_bounds(t, u, window: float) -> dict:
    """The actuation ``u`` (N, 9, channel order) against the paper's bounds: per channel group,
    the steady-state peak max |u| over the last ``window`` s (``measures.steady_state_peak``,
    the study's steady-state check), whether it is within the bound, and the last time |u|
    exceeds the bound anywhere in the run (None: never), and in that last excursion the
    channel furthest outside, its largest |u| and when.
    ``words`` is the verdict."""
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    peak = measures.steady_state_peak(t, u, window)
    start = float(max(t[0], t[-1] - window))
    groups = []
    for name, channels, bound, unit in paper.STEADY_STATE_BOUNDS:
        idx = [CHANNELS.index(ch) for ch in channels]
        a = np.abs(u[:, idx])
        out_mask = (a > bound).any(axis=1)
        outside = np.nonzero(out_mask)[0]
        last = None if outside.size == 0 else int(outside[-1])
        if last is not None:  # the last excursion: the samples outside up to ``last``
            inside = np.nonzero(~out_mask[:last])[0]
            first = 0 if inside.size == 0 else int(inside[-1]) + 1
            seg = a[first:last + 1]
            k, worst = np.unravel_index(int(np.argmax(seg / bound)), seg.shape)
            peak_at, worst = float(t[first + k]), int(worst)
        groups.append({
            "group": name, "channels": list(channels), "bound": bound, "unit": unit,
            "window_peak": _f(np.max(peak[idx])),
            "window_channel": channels[int(np.argmax(peak[idx]))],
            "within_window": bool(np.max(peak[idx]) <= bound),
            "last_outside": None if last is None else float(t[last]),
            "last_channel": None if last is None else channels[worst],
            "last_value": None if last is None else _f(a[first + k, worst]),
            "last_value_at": None if last is None else peak_at,
            "ever_outside": last is not None})
    within = all(g["within_window"] for g in groups)
    ever = [g for g in groups if g["ever_outside"]]
    late = max(ever, key=lambda g: g["last_outside"]) if ever else None
    if not ever:
        words = "within the paper's bounds throughout"
    elif within:
        words = (f"outside the paper's bounds until t = {late['last_outside']:.1f} s "
                 f"({late['last_channel']} up to {late['last_value']:.4g} {late['unit']} at "
                 f"t = {late['last_value_at']:.1f} s), within them over [{start:g}, {t[-1]:g}] s")
    else:
        names = [g["window_channel"] for g in groups if not g["within_window"]]
        words = (f"outside the paper's bounds over [{start:g}, {t[-1]:g}] s too "
                 f"({', '.join(names)})")
    return {"groups": groups, "within_window": within, "ever_outside": bool(ever),
            "window_start": start, "stop": float(t[-1]),
            "last_outside": None if late is None else late["last_outside"],
            "last_channel": None if late is None else late["last_channel"],
            "last_value": None if late is None else late["last_value"],
            "last_value_at": None if late is None else late["last_value_at"],
            "last_unit": None if late is None else late["unit"], "words": words}


def sliding_convergence(t, s, window: float) -> dict:
    """The sliding surfaces ``s`` (N, 9): max |s_i| over the last ``window`` s relative to
    |s_i(0)|, worst coordinate; whether they reach the origin and stay there (below VANISH of
    the start), keep a bounded residual (below 1) or not; whether any |s| falls below the log
    axis' LOG_FLOOR (then Fig. 9 says so)."""
    t, a = np.asarray(t, dtype=float), np.abs(np.asarray(s, dtype=float))
    late = np.max(a[measures.window(t, window)], axis=0) / np.maximum(a[0], 1e-300)
    worst = float(np.max(late))
    start = float(max(t[0], t[-1] - window))
    if worst < VANISH:
        words = "converge to the origin and stay there"
    elif worst < 1.0:
        words = "decrease; a bounded residual remains"
    else:
        words = "do not converge"
    below = bool(np.any(a < LOG_FLOOR))
    return {"worst": worst, "window_start": start, "vanish": VANISH, "below_floor": below,
            "floor": LOG_FLOOR, "category": ("vanishes" if worst < VANISH else
                                             "bounded" if worst < 1.0 else "grows"),
            "words": words,
            "floor_words": f"|s| < {LOG_FLOOR:g} drawn at {LOG_FLOOR:g}" if below else ""}


def y_range(t, signals, keep, fit_from: float) -> dict:
    """A symmetric y range fitted to the samples of ``signals`` (arrays over ``t``) shown
    (``keep``) at t >= ``fit_from``: the limit and whether it clips shown samples before
    (the words say so only then, with the largest |value| clipped)."""
    t = np.asarray(t, dtype=float)
    fitted = keep & (t >= fit_from)
    if not fitted.any():
        fitted = keep
    lim = 1.15 * max(float(np.max(np.abs(np.asarray(y)[fitted]))) for y in signals)
    top = max(float(np.max(np.abs(np.asarray(y)[keep]))) for y in signals)
    clipped = top > lim
    return {"lim": lim if lim > 0 else 1.0, "clipped": bool(clipped), "largest": top,
            "fit_from": float(fit_from),
            "words": (f"y range fitted to t >= {fit_from:g} s: the transient before (|u| up to "
                      f"{top:.3g}) is clipped" if clipped else "")}


def fuzzy_identity(fz) -> dict:
    """The fuzzy map ``fz`` (``spacerobot.fuzzy.FuzzyMap``): is it the identity on
    [-range, range], saturated at its output range outside?"""
    s = np.linspace(-fz.input_range, fz.input_range, 2001)
    err = float(np.max(np.abs(fz(s) - s)))
    outside = fz(np.array([-2.0, 2.0]) * fz.input_range)
    identity = err <= 1e-12 * fz.input_range
    saturates = bool(np.allclose(np.abs(outside), fz.output_range))
    r = f"[-{fz.input_range:g}, {fz.input_range:g}]"
    words = (f"identity on {r}" if identity else f"not the identity on {r} (up to {err:.2g} off)")
    if saturates:
        words += f", saturated at +-{fz.output_range:g} outside"
    return {"identity_error": err, "is_identity": bool(identity), "saturates": saturates,
            "words": words}
