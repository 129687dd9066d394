"""The paper's study end to end: six co-simulations, Table 4, bounds, chattering, figures, report.

    python -m study --ssp build/SpaceRobot.ssp --out results [--stop 30] [--step 1e-3]
                          [--jobs N] [--window 10] [--deviation D1 ... D9]

Runs the six cases (spacerobot.scenarios.CASES) through the co-simulation master, each in its own
process (one tqdm bar per run), then from the recorded CSVs writes, under ``--out``:

- ``<case>.csv`` (+ ``<case>.json`` status sidecar): time, q, qd, q_des, u, s, end effector;
- ``itae.csv`` (case,x,...,th3) and ``itae.md`` (ours against Table 4, ratios, FSMC < SMC);
- ``steady_state.md`` (max |u| over the last ``--window`` s against the paper's bounds);
- ``chattering.md`` (total variation per second, share of power above 10 Hz, SMC vs FSMC);
- ``fig3c_fuzzy_map.png``, ``fig6_desired.png``, ... ``fig11_fsmc_vs_smc.png``;
- ``motion-nominal.gif``, ``motion-disturbance.gif`` (FSMC beside SMC) and
  ``viewer-<condition>.html`` (interactive 3D, self-contained), by ``viewer.report``;
- ``report.md``, which embeds all of the above and says where we agree with the paper.

Every file is written to a temporary name and renamed, so a reader never sees half a file.
"""
from __future__ import annotations

import argparse
import functools
import multiprocessing
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from spacerobot.config import CHANNELS, COORDINATES, COORDINATE_UNITS, Q_START

from . import figures, metrics, paper
from cosim.algorithm import CoSimulation, check_run_arguments
from cosim.recorder import CsvRecorder, atomic_write_text, read_csv
from cosim.ssd import read_system_description, with_parameters
from spacerobot.scenarios import CASES
from viewer.report import write_motion

#: What each case's CSV holds (besides time).
RECORD = ([f"Plant.q.{c}" for c in COORDINATES] + [f"Plant.qd.{c}" for c in COORDINATES]
          + [f"Trajectory.q_des.{c}" for c in COORDINATES]
          + [f"Controller.u.{c}" for c in CHANNELS] + [f"Controller.s.{c}" for c in COORDINATES]
          + [f"Plant.ee.{a}" for a in "xyz"])
ITAE_20 = 20.0  # end of the manoeuvre: a second horizon for the ITAE, from the same runs


# -- running ------------------------------------------------------------------------------
def deviation_overrides(deviation) -> dict:
    """Parameter values that start the plant at Q_START + ``deviation`` (paper order, m, rad)."""
    return {f"Plant.q0.{c}": float(q) for c, q in zip(COORDINATES, Q_START + np.asarray(deviation))}


def run_case(ssp: str, case: str, out: str, stop: float, step: float, position: int = 0,
             bar: bool = True, deviation=None) -> dict:
    """Run one case through the master into ``out/<case>.csv``; return its status and wall time.
    ``deviation`` (9 values) overrides the case's initial deviation."""
    from tqdm import tqdm
    system = read_system_description(ssp, case)
    if deviation is not None:
        system = with_parameters(system, deviation_overrides(deviation))
    sim = CoSimulation(system, record=RECORD)
    recorder = CsvRecorder(Path(out) / f"{case}.csv")
    n_steps = int(round(stop / step))
    progress_bar = tqdm(total=n_steps, desc=f"{case:17s}", position=position, leave=True,
                        unit="step", mininterval=0.5, disable=not bar, dynamic_ncols=True)
    every = max(1, n_steps // 200)

    def progress(n: int, total: int) -> None:
        if n % every == 0 or n == total:
            progress_bar.update(n - progress_bar.n)

    tic = time.perf_counter()
    try:
        sim.run(stop=stop, step=step, start=0.0, recorder=recorder, progress=progress)
    finally:
        progress_bar.close()
    wall = time.perf_counter() - tic
    status = json.loads(recorder.sidecar.read_text())
    return {"case": case, "csv": str(recorder.path), "wall": wall, **status}


def run_all(ssp: Path, out: Path, stop: float, step: float, jobs: int, bar: bool = True,
            deviation=None) -> dict:
    """Run every case in a process pool of ``jobs`` workers; ``{case: status}``."""
    out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {case: pool.submit(run_case, str(ssp), case, str(out), stop, step, i, bar,
                                     deviation)
                   for i, case in enumerate(CASES)}
        return {case: f.result() for case, f in futures.items()}


# -- analysis -----------------------------------------------------------------------------
def analyse(runs: dict[str, dict], window: float) -> dict:
    """All the numbers of the report from the loaded runs ``{case: columns}``."""
    res = {"itae": {}, "itae20": {}, "peak": {}, "tv": {}, "hf": {}, "deviation": {},
           "settled": {}}
    for case, data in runs.items():
        t, e, u = data["time"], metrics.tracking_error(data), metrics.control(data)
        res["itae"][case] = metrics.itae(t, e)
        res["itae20"][case] = metrics.itae(t, e, ITAE_20) if t[-1] >= ITAE_20 else None
        res["peak"][case] = metrics.steady_state_peak(t, u, window)
        res["tv"][case] = metrics.total_variation_rate(t, u)
        res["hf"][case] = metrics.high_frequency_share(t, u, 10.0)
        res["deviation"][case] = 0.0 - e[0]  # q(0) - q_des(0), and no -0
        # max |e_i| over the steady-state window relative to |e_i(0)|: < 1 means convergence
        res["settled"][case] = np.max(np.abs(e[metrics.window(t, window)]), axis=0) / np.maximum(
            np.abs(e[0]), 1e-300)
    t = next(iter(runs.values()))["time"]
    res.update(stop=float(t[-1]), step=float(t[1] - t[0]), n=len(t), window=min(window, t[-1]))
    return res


def _fmt(v: float) -> str:
    return f"{v:.3e}"


def _row(cells) -> str:
    return "| " + " | ".join(cells) + " |"


def itae_csv(res: dict) -> str:
    lines = ["case," + ",".join(COORDINATES)]
    for case in CASES:
        lines.append(case + "," + ",".join(repr(float(v)) for v in res["itae"][case]))
    return "\n".join(lines) + "\n"


def fsmc_better(table: dict) -> dict:
    """{condition: bool array}: FSMC ITAE < SMC ITAE per column."""
    return {c: np.asarray(table[f"fsmc-{c}"]) < np.asarray(table[f"smc-{c}"])
            for c in paper.CONDITIONS}


def itae_markdown(res: dict, level: int = 1) -> str:
    h = "#" * level
    head = _row(["case", "source"] + [f"{c} [{u}·s²]" for c, u in zip(COORDINATES,
                                                                       COORDINATE_UNITS)])
    sep = "|" + "---|" * 11
    out = [f"{h} ITAE = ∫₀ᵀ t |e_i(t)| dt, T = {res['stop']:g} s, h = {res['step']:g} s "
           "(trapezoid on the recorded samples)", "",
           "Ours (co-simulation of the FMUs) against the paper's Table 4, and the ratio "
           "ours / paper. The FSMC-nominal row is fitted (it sets the initial deviation); the "
           "other five rows are predictions.", "", head, sep]
    for case in CASES:
        ours, theirs = res["itae"][case], paper.table4(case)
        out.append(_row([f"**{case}**", "ours"] + [_fmt(v) for v in ours]))
        out.append(_row(["", "Table 4"] + [_fmt(v) for v in theirs]))
        out.append(_row(["", "ratio"] + [f"{v:.2f}" for v in ours / theirs]))
    out += ["", f"{h}# Does FSMC have the smaller ITAE (FSMC < SMC)?", "",
            _row(["condition", "source"] + list(COORDINATES) + ["count"]), "|" + "---|" * 12]
    ours_b = fsmc_better(res["itae"])
    paper_b = fsmc_better({c: paper.table4(c) for c in CASES})
    yes = lambda b: "yes" if b else "**no**"  # noqa: E731
    for cond in paper.CONDITIONS:
        for name, b in (("ours", ours_b[cond]), ("Table 4", paper_b[cond])):
            out.append(_row([cond if name == "ours" else "", name] + [yes(v) for v in b]
                            + [f"{int(b.sum())}/9"]))
    if all(v is not None for v in res["itae20"].values()):
        out += ["", f"{h}# Horizon sensitivity: ITAE over [0, {ITAE_20:g} s] (end of the "
                "manoeuvre), same runs", "", _row(["case"] + list(COORDINATES)
                                                  + ["ratio T20/T30, median"]),
                "|" + "---|" * 11]
        for case in CASES:
            v = res["itae20"][case]
            out.append(_row([case] + [_fmt(x) for x in v]
                            + [f"{np.median(v / res['itae'][case]):.3f}"]))
    return "\n".join(out) + "\n"


def steady_markdown(res: dict, level: int = 1) -> str:
    h = "#" * level
    w = res["window"]
    lo = res["stop"] - w
    out = [f"{h} Steady-state actuation: max |u| over t in [{lo:g}, {res['stop']:g}] s "
           f"(the last {w:g} s)", "",
           "Paper (text under Fig. 8): joint torques within ±0.5 N m, base torques within ±2 N m,"
           " base thrust within ±1 N at steady state.", ""]
    head = ["case"]
    for group, channels, bound, unit in paper.STEADY_STATE_BOUNDS:
        head += [f"{ch} [{unit}]" for ch in channels] + [f"{group} ≤ {bound:g}?"]
    out += [_row(head), "|" + "---|" * len(head)]
    for case in CASES:
        peak = dict(zip(CHANNELS, res["peak"][case]))
        cells = [case]
        for _, channels, bound, _ in paper.STEADY_STATE_BOUNDS:
            vals = [peak[ch] for ch in channels]
            cells += [f"{v:.3g}" for v in vals]
            cells.append("yes" if max(vals) <= bound else "**no**")
        out.append(_row(cells))
    return "\n".join(out) + "\n"


def within_bounds(res: dict, case: str) -> bool:
    peak = dict(zip(CHANNELS, res["peak"][case]))
    return all(peak[ch] <= bound for _, chs, bound, _ in paper.STEADY_STATE_BOUNDS for ch in chs)


def chattering_markdown(res: dict, level: int = 1) -> str:
    h = "#" * level
    units = ["N/s"] * 3 + ["N m/s"] * 6
    out = [f"{h} Chattering of the control signals over the whole run [0, {res['stop']:g}] s", "",
           "TV = total variation per second, Σ|u(t_{n+1}) − u(t_n)| / T: a smooth signal of "
           "amplitude A at f Hz gives ≈ 4Af, a sign flipping every step h gives 2A/h. "
           "HF = share of the signal's power (mean removed, Hann window) above 10 Hz.", ""]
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


def _figure_jobs(runs: dict, out: Path) -> dict[str, tuple]:
    """Every figure as (function, args), so they can be drawn in parallel."""
    nominal = runs["fsmc-nominal"]
    stop = nominal["time"][-1]
    zoom = (min(10.0, stop / 2), min(10.0, stop / 2) + 20 * (nominal["time"][1] - nominal["time"][0]))
    return {
        "fig3c": (figures.fig3c_fuzzy_map, out / "fig3c_fuzzy_map.png"),
        "fig6": (figures.fig6_desired, nominal, out / "fig6_desired.png"),
        "fig7": (figures.fig7_tracking, nominal, out / "fig7_tracking.png", "fsmc-nominal"),
        "fig8": (figures.fig8_actuation, nominal, out / "fig8_actuation.png", "fsmc-nominal"),
        "fig9": (figures.fig9_sliding, nominal, out / "fig9_sliding.png", "fsmc-nominal"),
        "fig10": (figures.fig10_disturbance, runs["fsmc-disturbance"],
                  out / "fig10_disturbance.png", "fsmc-disturbance", runs["smc-disturbance"],
                  "smc-disturbance"),
        "fig11": (figures.fig11_fsmc_vs_smc, nominal, runs["smc-nominal"],
                  out / "fig11_fsmc_vs_smc.png", "nominal"),
        "fig11zoom": (functools.partial(figures.fig11_fsmc_vs_smc, zoom=zoom), nominal,
                      runs["smc-nominal"], out / "fig11_fsmc_vs_smc_zoom.png", "nominal"),
    }


_FIGURES: dict = {}  # the jobs, inherited by forked workers (no pickling of the runs)


def _draw(name: str) -> Path:
    f, *args = _FIGURES[name]
    return f(*args)


def make_figures(runs: dict, out: Path, jobs: int = 1) -> dict[str, Path]:
    """Draw every figure, on ``jobs`` forked processes (matplotlib is the slow part)."""
    _FIGURES.clear()
    _FIGURES.update(_figure_jobs(runs, out))
    names = sorted(_FIGURES, key=lambda n: n != "fig11")  # the slowest first
    if jobs <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return {name: _draw(name) for name in names}
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("fork")) as pool:
        return dict(zip(names, pool.map(_draw, names)))


# -- report -------------------------------------------------------------------------------
def _ratio_summary(res: dict, case: str) -> str:
    r = res["itae"][case] / paper.table4(case)
    close = [c for c, v in zip(COORDINATES, r) if 0.8 <= v <= 1.25]
    return (f"ratio ours/paper {r.min():.2f} to {r.max():.2f} (median {np.median(r):.2f}); "
            f"within ±25 % for {len(close)}/9 columns" + (f" ({', '.join(close)})" if close
                                                           else ""))


def report_markdown(res: dict, statuses: dict, wall_runs: float, paths: dict, args) -> str:
    itae, t4 = res["itae"], {c: paper.table4(c) for c in CASES}
    ours_b, paper_b = fsmc_better(itae), fsmc_better(t4)
    dev = res["deviation"]["fsmc-nominal"]
    dev_same = all(np.allclose(dev, d) for d in res["deviation"].values())
    k = itae["fsmc-nominal"] / np.abs(dev)
    tv = {cond: np.median(res["tv"][f"smc-{cond}"] / res["tv"][f"fsmc-{cond}"])
          for cond in paper.CONDITIONS}
    ratio = lambda case: itae[case] / t4[case]  # noqa: E731
    smc_over_fsmc = itae["smc-nominal"] / itae["fsmc-nominal"]
    dist_growth = itae["fsmc-disturbance"] / itae["fsmc-nominal"]
    dist_growth_smc = itae["smc-disturbance"] / itae["smc-nominal"]
    paper_dist_growth = t4["fsmc-disturbance"] / t4["fsmc-nominal"]
    par = itae["fsmc-parametric"] / itae["fsmc-nominal"]
    fig = lambda key, alt: f"![{alt}]({paths[key].name})"  # noqa: E731
    walls = ", ".join(f"{c} {s['wall']:.1f} s" for c, s in statuses.items())
    if args.analyse_only:
        walls = "runs not repeated: --analyse-only re-read the CSVs"
    L = []
    L += ["# Reproduction of Shibabw & Tamiru, FSMC of a free-flying space robot: study report",
          "",
          f"Generated by `python -m study --ssp {args.ssp} --out {args.out}` "
          f"(horizon T = {res['stop']:g} s, communication step h = {res['step']:g} s, "
          f"{res['n']} samples per run). All six cases ran through the co-simulation master on "
          f"the four FMUs of `{Path(args.ssp).name}` ({len(statuses)} runs, {args.jobs} "
          f"parallel workers; wall time of the runs {wall_runs:.1f} s: {walls}). How the "
          "initial deviation was fitted and why the horizon is 30 s: `docs/reproduction.md`.",
          "",
          "## Setup in one paragraph", "",
          "Plant = the 9-DOF free-flying robot (base position, roll-pitch-yaw attitude, three "
          "joints), zero gravity, Table 2/3 parameters; controller = Eq. 20-26 cleaned "
          "(`docs/conventions.md`) with Kp = 3, Ki = 1.5, Ks = 2, G = 0.1 (× I9); reference = "
          "quintic manoeuvre over 20 s, then hold. Actuation is physical: base force (N, "
          "inertial), base torque (N m, body frame), joint torques (N m). The plant starts off "
          "the reference by the fitted deviation q(0) − q_des(0) = "
          "[" + ", ".join(f"{v:.4g}" for v in dev) + "] (m, m, m, rad × 6)"
          + (", the same in all six runs" if dev_same else ", NOT the same in all runs (!)")
          + ".", "",
          "## Verdict at a glance", "",
          f"- **Table 4, FSMC nominal** (the fitted row): ratios "
          f"{ratio('fsmc-nominal').min():.3f} to {ratio('fsmc-nominal').max():.3f} — by "
          "construction, not a test of the model.",
          f"- **FSMC < SMC (the paper's headline)**: ours holds in "
          f"{int(ours_b['nominal'].sum())}/9 (nominal), {int(ours_b['disturbance'].sum())}/9 "
          f"(disturbance), {int(ours_b['parametric'].sum())}/9 (parametric) columns; the paper's "
          f"table in {int(paper_b['nominal'].sum())}/9, {int(paper_b['disturbance'].sum())}/9, "
          f"{int(paper_b['parametric'].sum())}/9. **We do not reproduce it** — and with the "
          "stated law and an exact model we cannot (reason below).",
          f"- **Chattering**: SMC's control signals have a median {tv['nominal']:.0f}× "
          f"(nominal), {tv['disturbance']:.0f}× (disturbance), {tv['parametric']:.0f}× "
          "(parametric) the total variation of FSMC's: **reproduced** (Fig. 11).",
          "- **Steady-state bounds** (last "
          f"{res['window']:g} s): FSMC within the paper's bounds in "
          + ", ".join(f"{c} {'yes' if within_bounds(res, c) else 'no'}"
                      for c in CASES if c.startswith("fsmc"))
          + "; SMC: " + ", ".join(f"{c} {'yes' if within_bounds(res, c) else 'no'}"
                                  for c in CASES if c.startswith("smc")) + ".",
          "- **Convergence** (Fig. 7, 9): max |e_i| over the last "
          f"{res['window']:g} s relative to |e_i(0)|, worst coordinate: "
          + ", ".join(f"{c} {res['settled'][c].max():.1e}" for c in CASES)
          + ". In the nominal and parametric cases the errors vanish"
          + (" (**reproduced**)" if all(res["settled"][c].max() < 1e-2 for c in CASES
                                      if not c.endswith("disturbance")) else
             " only partly over this horizon")
          + "; with the disturbance a bounded residual error remains (Fig. 10).", ""]

    L += ["## Table 4: ITAE", "", paths["itae_md_text"], ""]

    L += ["### Row by row", "",
          f"**FSMC nominal** — {_ratio_summary(res, 'fsmc-nominal')}. Fitted: with the exact "
          "model and no disturbance the closed loop gives every coordinate the same linear "
          "error dynamics ṡ = −(Ks + G)s (the fuzzy map is the identity on [−5, 5] and "
          f"|s(0)| = Kp|e(0)| ≤ {3 * np.abs(dev).max():.2f}), so ITAE_i = K|e_i(0)| with "
          f"K = {np.median(k):.4f} s² in all nine columns (spread "
          f"{k.min():.4f}–{k.max():.4f}); each deviation is Table 4 / K. The sign of the "
          "deviation is not identifiable from this row (we take it positive). The fitted "
          "deviations come in round ratios, x:y:z = 1 : 3.00 : 2.00 and θ1:θ2:θ3 = "
          "1 : 4.00 : 2.00, as if the paper had used round values (e.g. 25, 75, 50 mm and "
          "1.25°, 5°, 2.5°) with a K about 1 % larger than ours (2.021 s²; its horizon, solver"
          " or step are unknown) — evidence that Table 4's nominal FSMC row indeed comes from "
          "this proportional regime.", "",
          f"**SMC nominal** — {_ratio_summary(res, 'smc-nominal')}. Ours is *smaller* than "
          f"FSMC's in {int((~ours_b['nominal']).sum())}/9 columns (SMC/FSMC "
          f"{smc_over_fsmc.min():.2f}–{smc_over_fsmc.max():.2f}), the paper's larger in 8/9 "
          "(1.30–1.52, ψ excepted). This is not a numerical accident: with the exact model "
          "both laws give ṡ = −Ks s − G f(s), with f(s) = s (FSMC, |s| ≤ 5) or sgn(s) (SMC). "
          "For |s| < 1, |sgn(s)| > |s|, so SMC's reaching term is the stronger one; here "
          f"|s| ≤ {3 * np.abs(dev).max():.2f} from the start on (|s| only decreases), so SMC reaches s = 0 in finite time "
          "(and then slides with e decaying as ë + Kp ė + Ki e = 0) while FSMC's s decays "
          "only exponentially. With the paper's gains FSMC can only beat SMC for |s| > 1, or "
          "through effects the paper does not describe (a boundary layer, a different "
          "discretisation of the SMC, a model mismatch). The paper's ψ entry, where its SMC "
          f"*is* better, agrees with ours to {abs(ratio('smc-nominal')[5] - 1) * 100:.0f} %.",
          "",
          f"**FSMC disturbance** — {_ratio_summary(res, 'fsmc-disturbance')}. Direction "
          "agrees: the disturbance raises the ITAE (ours ×"
          f"{dist_growth.min():.2f}–{dist_growth.max():.0f}, paper ×"
          f"{paper_dist_growth.min():.2f}–{paper_dist_growth.max():.0f}, largest on θ3 in "
          "both); the magnitude does not agree. The FSMC is a linear law inside |s| ≤ 5, so a sinusoidal"
          " disturbance acceleration a_d = H⁻¹τ_d of frequency ω leaves a persistent error of "
          "amplitude |a_d| / (|jω + Ks + G| · |jω + Kp + Ki/(jω)|), never zero, which the "
          "ITAE weights with t: the result grows roughly with T² and depends strongly on the "
          f"unstated horizon (over [0, 20 s] the median entry is "
          + (f"{np.median(res['itae20']['fsmc-disturbance'] / itae['fsmc-disturbance']):.2f}"
             if res["itae20"]["fsmc-disturbance"] is not None else "n/a")
          + " of ours at 30 s). Further unknowns: the sign of τ_d (Eq. 19 puts it on the "
          "left-hand side; we apply −τ_d as the wrench, `docs/conventions.md`), the frame of "
          "the base torque disturbance (ours: body frame, a physical torque; the paper's may "
          "be a generalized force on the Euler angles), and the light last link, whose "
          "effective inertia makes θ3 the most sensitive column.", "",
          f"**SMC disturbance** — {_ratio_summary(res, 'smc-disturbance')}. Ours stays close "
          f"to SMC nominal (×{dist_growth_smc.min():.2f}–{dist_growth_smc.max():.1f}) except "
          "where the disturbance acceleration H⁻¹τ_d exceeds the switching gain G = 0.1 (θ3): "
          "the sgn term rejects a bounded disturbance smaller than G, the linear FSMC term "
          "does not. Hence FSMC < SMC fails in the disturbance case too, while the paper "
          "reports FSMC better in 7/9 columns.", "",
          f"**FSMC parametric** — {_ratio_summary(res, 'fsmc-parametric')}. Ours ×"
          f"{par.min():.2f}–{par.max():.2f} of nominal (paper ×"
          f"{(t4['fsmc-parametric'] / t4['fsmc-nominal']).min():.2f}–"
          f"{(t4['fsmc-parametric'] / t4['fsmc-nominal']).max():.2f}): a 10 % lighter base and "
          "a 10 % heavier last link barely change a computed-torque loop. The paper's θ3 entry "
          "1.650e-2 is ~5× below its own nominal 8.817e-2 although the mismatch is on link 3; "
          "it is most likely a misprint (1.650e-1?).", "",
          f"**SMC parametric** — {_ratio_summary(res, 'smc-parametric')}. As for SMC nominal: "
          "the ordering is reversed, for the same reason.", ""]

    L += ["## Steady-state bounds (Fig. 8)", "", paths["steady_md_text"], "",
          "The FSMC signals settle to the small torques needed to hold the final pose (nominal) "
          "or to cancel the disturbance, well within the bounds. The SMC signals do not, "
          "because of chattering: at steady state each channel switches by ±G·H_ii between "
          "samples (e.g. ≈ ±0.1 × 128 kg ≈ ±13 N of thrust), which is what the paper's Fig. 11 "
          "shows and why its bounds are quoted for the FSMC. Our base torques are physical "
          "body-frame torques; the paper's are probably generalized forces on the Euler "
          "angles (E^T τ_body); at the final attitude (0, 0, 0) they coincide, so the "
          "steady-state comparison is unaffected.", ""]

    L += ["## Chattering (Fig. 11)", "", paths["chatter_md_text"], ""]

    L += ["## Figures", "",
          "### Fig. 3c — fuzzy input-output map", "", fig("fig3c", "fuzzy map"), "",
          "With 7 evenly spaced triangles of half-width equal to their spacing and singletons at "
          "the same centres, the weighted average is exactly the identity on [−5, 5] (saturated "
          "outside): the FSMC is the saturated linear law Ks s + G sat(s, 5). The paper's "
          "Fig. 3c is this curve.", "",
          "### Fig. 6 — desired trajectories", "", fig("fig6", "desired trajectories"), "",
          "### Fig. 7 — tracking (FSMC nominal)", "", fig("fig7", "tracking"), "",
          "### Fig. 8 — torques and forces (FSMC nominal)", "", fig("fig8", "actuation"), "",
          "### Fig. 9 — sliding surfaces (FSMC nominal)", "", fig("fig9", "sliding surfaces"), "",
          "### Fig. 10 — errors and actuation with disturbance", "",
          fig("fig10", "disturbance"), "",
          "### Fig. 11 — FSMC against SMC", "", fig("fig11", "FSMC vs SMC"), "",
          fig("fig11zoom", "FSMC vs SMC, zoom"), ""]

    L += ["## What differs from the paper, and why", "",
          "| item | paper | here | effect |", "|---|---|---|---|",
          "| initial deviation | \"an initial deviation\", no value | fitted to the FSMC "
          "nominal row, positive sign | FSMC-nominal row exact; sign changes the other rows by "
          "a few % (`docs/reproduction.md`) |",
          f"| ITAE horizon | not stated | T = {res['stop']:g} s (20 s manoeuvre + 10 s hold); "
          f"T = {ITAE_20:g} s also shown | nominal rows insensitive, disturbance rows ∝ ~T² |",
          f"| step | not stated (MATLAB/Simulink) | fixed h = {res['step']:g} s, RK4 plant, "
          "zero-order hold | sets the SMC chattering frequency (1/(2h)) |",
          "| sign of τ_d | left-hand side of Eq. 19 | wrench = −τ_d | FSMC disturbance errors"
          " flip sign, magnitudes similar |",
          "| fuzzy map | Fig. 3, Eq. 28 garbled | exact zero-order Sugeno, = saturated identity"
          " | FSMC = linear reaching law: weaker than sgn near s = 0 |",
          "| Eq. 26 | adds τ_d + Δu twice | neither added (unknown to the controller) | — |",
          "| base torques | probably generalized forces on Euler angles | physical body torques"
          " | differ during the transient (θ(0) = 20°), equal at zero attitude |",
          "| Eq. 1, 2, 29, 30 | misprints | corrected (`docs/conventions.md`) | — |", ""]
    return "\n".join(L) + "\n"


def write_outputs(out: Path, statuses: dict, wall_runs: float, args, tic: float) -> dict:
    runs = {case: read_csv(out / f"{case}.csv") for case in CASES}
    res = analyse(runs, args.window)
    atomic_write_text(out / "itae.csv", itae_csv(res))
    itae_md = itae_markdown(res)
    atomic_write_text(out / "itae.md", itae_md)
    steady_md = steady_markdown(res)
    atomic_write_text(out / "steady_state.md", steady_md)
    chatter_md = chattering_markdown(res)
    atomic_write_text(out / "chattering.md", chatter_md)
    paths = make_figures(runs, out, args.jobs)
    paths.update(itae_md_text=itae_markdown(res, 3), steady_md_text=steady_markdown(res, 3),
                 chatter_md_text=chattering_markdown(res, 3))
    motion = write_motion(out, runs, {c: (f"fsmc-{c}", f"smc-{c}") for c in paper.CONDITIONS},
                          gifs=("nominal", "disturbance"), jobs=args.jobs)
    wall = time.perf_counter() - tic
    atomic_write_text(out / "report.md", report_markdown(res, statuses, wall_runs, paths, args)
                 + "\n".join(motion)
                 + f"\n---\nStudy wall time: {wall:.1f} s (runs {wall_runs:.1f} s, analysis, "
                 f"figures and report {wall - wall_runs:.1f} s) on {os.cpu_count()} cores.\n")
    return res


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=Path("build/SpaceRobot.ssp"))
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--stop", type=float, default=30.0, help="horizon [s] (default 30)")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="parallel processes (default: number of cores)")
    parser.add_argument("--window", type=float, default=10.0,
                        help="steady-state window: the last WINDOW s (default 10)")
    parser.add_argument("--deviation", type=float, nargs=9, metavar="D",
                        help="initial deviation q(0) - q_des(0), paper order x y z phi theta "
                             "psi th1 th2 th3 [m, rad] (default: the fitted one of the SSP)")
    parser.add_argument("--no-progress", action="store_true", help="no tqdm bars")
    parser.add_argument("--analyse-only", action="store_true",
                        help="skip the runs, re-analyse the CSVs already in --out")
    args = parser.parse_args(argv)
    try:
        check_run_arguments(0.0, args.stop, args.step)
        if args.jobs < 1:
            raise ValueError(f"--jobs {args.jobs}: must be >= 1")
        if not args.window > 0:
            raise ValueError(f"--window {args.window}: must be > 0 s")
        if not args.analyse_only and not args.ssp.is_file():
            raise ValueError(f"--ssp {args.ssp}: no such file (run `make build` first)")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    tic = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.analyse_only:
        statuses = {c: {"wall": float("nan")} for c in CASES}
    else:
        statuses = run_all(args.ssp, args.out, args.stop, args.step, args.jobs,
                           bar=not args.no_progress, deviation=args.deviation)
        failed = [c for c, s in statuses.items() if not s.get("complete")]
        if failed:
            print(f"error: runs did not complete: {', '.join(failed)}", file=sys.stderr)
            return 1
    wall_runs = time.perf_counter() - tic
    res = write_outputs(args.out, statuses, wall_runs, args, tic)
    wall = time.perf_counter() - tic
    print(f"\nstudy: {len(CASES)} cases x {res['stop']:g} s at h = {res['step']:g} s, "
          f"{args.jobs} workers: runs {wall_runs:.1f} s, total wall time {wall:.1f} s "
          f"-> {args.out}/report.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
