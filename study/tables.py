"""The study's tables, as files and as sections of the report: itae.csv, itae.md,
steady_state.md, chattering.md.

Each function renders the per-case numbers of ``study.analysis`` (``res``) and, for the
verdicts (FSMC < SMC, within the bounds), the facts of ``study.facts``, so a table never
decides anything the report does not. ``level`` is the Markdown heading level of the table's
title (1 for the files, 3 inside the report).
"""
from __future__ import annotations


from spacerobot.config import CHANNEL_UNITS, CHANNELS, COORDINATE_UNITS, COORDINATES

from . import paper


def _fmt(v: float) -> str:
    return f"{v:.3e}"


def _row(cells) -> str:
    return "| " + " | ".join(cells) + " |"


def _yes(b: bool) -> str:
    return "yes" if b else "**no**"


def itae_csv(res: dict) -> str:
    """``case,x,...,th3`` and one row per case, every value with all its digits (repr)."""
    lines = ["case," + ",".join(COORDINATES)]
    for case in paper.PAPER_VARIANTS:
        lines.append(case + "," + ",".join(repr(float(v)) for v in res["itae"][case]))
    return "\n".join(lines) + "\n"


def itae_markdown(res: dict, facts: dict, level: int = 1) -> str:
    """Ours against Table 4 with ratios, FSMC < SMC per column, the ITAE over [0, 20 s]."""
    h = "#" * level
    n = len(COORDINATES)
    head = _row(["case", "source"] + [f"{c} [{u}·s²]" for c, u in zip(COORDINATES,
                                                                       COORDINATE_UNITS)])
    sep = "|" + "---|" * (n + 2)
    fit = facts["fit"]
    if not facts["setup"]["deviation_is_fitted"]:
        rows = ("The initial deviation is not the fitted one (`--deviation`): every row is a "
                "prediction.")
    elif fit["same_horizon"]:
        rows = ("The FSMC-nominal row is fitted (it sets the initial deviation); the other five "
                "rows are predictions.")
    else:
        rows = (f"The initial deviation was fitted to the FSMC-nominal row at T = "
                f"{fit['horizon']:g} s, h = {fit['step']:g} s; at this horizon every row is a "
                "prediction.")
    out = [f"{h} ITAE = ∫₀ᵀ t |e_i(t)| dt, T = {res['stop']:g} s, h = {res['step']:g} s "
           "(trapezoid on the recorded samples)", "",
           f"Ours (co-simulation of the FMUs) against the paper's Table 4, and the ratio "
           f"ours / paper. {rows}", "", head, sep]
    for case in paper.PAPER_VARIANTS:
        ours, theirs = res["itae"][case], paper.table4(case)
        out.append(_row([f"**{case}**", "ours"] + [_fmt(v) for v in ours]))
        out.append(_row(["", "Table 4"] + [_fmt(v) for v in theirs]))
        out.append(_row(["", "ratio"] + [f"{v:.2f}" for v in ours / theirs]))
    out += ["", f"{h}# Does FSMC have the smaller ITAE (FSMC < SMC)?", "",
            _row(["condition", "source"] + list(COORDINATES) + ["count"]),
            "|" + "---|" * (n + 3)]
    for cond in paper.CONDITIONS:
        verdicts = facts["headline"]["conditions"][cond]
        for name, key in (("ours", "ours"), ("Table 4", "paper")):
            b = verdicts[key]
            out.append(_row([cond if name == "ours" else "", name] + [_yes(v) for v in b]
                            + [f"{verdicts[key + '_count']}/{n}"]))
    if facts["horizon"]["has_itae20"]:
        t20 = facts["horizon"]["itae20"]
        out += ["", f"{h}# Horizon sensitivity: ITAE over [0, {t20:g} s] (end of the "
                "manoeuvre), same runs", "", _row(["case"] + list(COORDINATES)
                                                  + [f"ratio T{t20:g}/T{res['stop']:g}, median"]),
                "|" + "---|" * (n + 2)]
        for case in paper.PAPER_VARIANTS:
            v = res["itae20"][case]
            out.append(_row([case] + [_fmt(x) for x in v]
                            + [f"{facts['horizon_sensitivity']['median'][case]:.3f}"]))
    return "\n".join(out) + "\n"


def _bounds_sentence() -> str:
    return ", ".join(f"{group} within ±{bound:g} {unit}"
                     for group, _, bound, unit in paper.STEADY_STATE_BOUNDS)


def steady_markdown(res: dict, facts: dict, level: int = 1) -> str:
    """Max |u| over the steady-state window per channel, and per group: within the bound?"""
    h = "#" * level
    hz = facts["horizon"]
    w = hz["window"]
    out = [f"{h} Steady-state actuation: max |u| over t in [{hz['window_start']:g}, "
           f"{res['stop']:g}] s (the last {w:g} s)", "",
           f"Paper (text under Fig. 8): {_bounds_sentence()} at steady state.", ""]
    head = ["case"]
    for group, channels, bound, unit in paper.STEADY_STATE_BOUNDS:
        head += [f"{ch} [{unit}]" for ch in channels] + [f"{group} ≤ {bound:g}?"]
    out += [_row(head), "|" + "---|" * len(head)]
    for case in paper.PAPER_VARIANTS:
        peak = dict(zip(CHANNELS, res["peak"][case]))
        verdicts = facts["steady"]["cases"][case]["groups"]
        cells = [case]
        for group, channels, _, _ in paper.STEADY_STATE_BOUNDS:
            cells += [f"{peak[ch]:.3g}" for ch in channels]
            cells.append(_yes(verdicts[group]))
        out.append(_row(cells))
    return "\n".join(out) + "\n"


def chattering_markdown(res: dict, facts: dict, level: int = 1) -> str:
    """Total variation per second and high-frequency share per channel, FSMC against SMC."""
    h = "#" * level
    units = [u.replace(".", " ") + "/s" for u in CHANNEL_UNITS]
    cut = facts["chattering"]["hf_cutoff"]
    out = [f"{h} Chattering of the control signals over the whole run [0, {res['stop']:g}] s", "",
           "TV = total variation per second, Σ|u(t_{n+1}) − u(t_n)| / T: a smooth signal of "
           "amplitude A at f Hz gives ≈ 4Af, a sign flipping every step h gives 2A/h. "
           f"HF = share of the signal's power (mean removed, Hann window) above {cut:g} Hz.", ""]
    for cond in paper.CONDITIONS:
        f, s = f"fsmc-{cond}", f"smc-{cond}"
        out += [f"{h}# {cond}", "", _row(["channel", "TV FSMC", "TV SMC", "TV SMC/FSMC",
                                        "HF FSMC", "HF SMC"]), "|---|---|---|---|---|---|"]
        for i, ch in enumerate(CHANNELS):
            tf, ts = res["tv"][f][i], res["tv"][s][i]
            out.append(_row([f"{ch} [{units[i]}]", f"{tf:.3g}", f"{ts:.3g}",
                             f"{ts / tf:.0f}" if tf > 0 else "inf",
                             f"{100 * res['hf'][f][i]:.2g} %", f"{100 * res['hf'][s][i]:.3g} %"]))
        out.append("")
    return "\n".join(out)
