"""The facts of the study report: every number and every verdict it states about our results.

``study_facts(res, loops, run)`` turns the per-case numbers of ``study.analysis`` and the
model the runs used (``spacerobot.variants``) into one plain dict of str, bool, int, float and
None, in lists and dicts (JSON-serialisable; NaN and infinity become None). The report template
(``study/templates/report.md.j2``, ``study.report``) and the tables (``study.tables``) only format
these facts and choose their words by them; what the paper says comes from ``study.paper``.

Column lists are in paper order (``spacerobot.config.COORDINATES``), channel lists in actuation
order (``CHANNELS``). Units: ITAE in m s^2 or rad s^2, time in s, |s| in m/s or rad/s,
actuation in N or N m, angles of the setup in degrees where the key says ``_deg``.
"""
from __future__ import annotations

import math
from itertools import groupby

import numpy as np

from spacerobot.attitude import generalized_from_body_torque
from spacerobot.config import CHANNELS, COORDINATE_UNITS, COORDINATES, DEG
from spacerobot.dynamics import RobotDynamics, generalized_force
from spacerobot.variants import INITIAL_DEVIATION, STEP, STOP_TIME
from spacerobot.simulation import ClosedLoop
from spacerobot.trajectory import quintic

from . import paper, verdicts
from .analysis import HF_CUTOFF, ITAE_20, REACH_TOL
from .fit import DIGITS

#: A ratio ours / paper "agrees" within a factor 1.25 either way (0.8 to 1.25, "+-25 %").
CLOSE_FACTOR = 1.25
CLOSE = (1.0 / CLOSE_FACTOR, CLOSE_FACTOR)
#: An error "vanishes" when its max over the steady-state window is below this share of |e(0)|.
VANISH = 1e-2
#: SMC "stays close to nominal" in a column when the disturbance changes its ITAE by <= 10 %.
CHANGED = 0.1
#: ITAE_i / |dev_i| is "one K for all columns" when max/min - 1 is below 1 %.
PROPORTIONAL = 0.01
#: Fitted deviation ratios are "round" when within 1 % of the guessed round ratios.
ROUND = 0.01
#: Samples of the disturbance over the steady-state window for max |H^-1 tau_d|.
DISTURBANCE_SAMPLES = 201
GAIN_LABELS = (("Kp", "kp"), ("Ki", "ki"), ("Ks", "ks"), ("G", "g"))


def _num(x) -> float | None:
    """A float, or None for NaN and infinity (JSON has neither)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _nums(a) -> list:
    return [_num(v) for v in np.asarray(a, dtype=float).ravel()]


def _cols(mask) -> list[str]:
    return [c for c, m in zip(COORDINATES, mask) if m]


def _range(a) -> dict:
    a = np.asarray(a, dtype=float)
    return {"min": _num(a.min()), "max": _num(a.max()), "median": _num(np.median(a))}


def _ratio(num, den) -> np.ndarray:
    """num / den elementwise, inf where den is 0 (0 / 0 gives 1: equal signals)."""
    num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0),
                        np.where(num > 0, np.inf, 1.0))


def _final_pose(scn: ClosedLoop, stop: float) -> np.ndarray:
    """Desired pose at the end of the run (the held end of the manoeuvre once stop >= tf)."""
    traj = scn.trajectory
    return quintic(stop, traj.q_start, traj.q_end, traj.t0, traj.tf)[0]


def run_facts(run: dict, res: dict) -> dict:
    """How the runs were made: ``run`` = ssp, out, jobs, wall_runs (s), walls ({case: s} or
    None when the runs were not repeated), from the command line."""
    return {**run, "ssp_name": str(run["ssp"]).replace("\\", "/").rsplit("/", 1)[-1],
            "n_runs": len(res["itae"])}


def horizon_facts(res: dict) -> dict:
    """Horizon T, step h, samples, steady-state window [T - w, T], the second ITAE horizon."""
    return {"stop": res["stop"], "step": res["step"], "n": res["n"],
            "window": float(res["window"]), "window_start": res["stop"] - float(res["window"]),
            "itae20": ITAE_20, "has_itae20": all(v is not None for v in res["itae20"].values()),
            "chatter_frequency": 1.0 / (2.0 * res["step"])}


def gain_facts(loops: dict[str, ClosedLoop]) -> dict:
    """Each gain diagonal: its values, whether uniform (then ``value``), same in all cases."""
    first = loops["fsmc-nominal"].controller.gains
    out = {}
    for label, key in GAIN_LABELS:
        values = np.asarray(getattr(first, key), dtype=float)
        out[label] = {"values": _nums(values), "uniform": bool(np.all(values == values[0])),
                      "value": float(values[0]),
                      "same_in_all_cases": all(np.array_equal(getattr(s.controller.gains, key),
                                                              values)
                                               for s in loops.values())}
    return out


def setup_facts(res: dict, loops: dict[str, ClosedLoop]) -> dict:
    """The model and inputs the runs used, and checks that the runs used them."""
    nom = loops["fsmc-nominal"]
    dev = np.asarray(res["deviation"]["fsmc-nominal"], dtype=float)
    gains = nom.controller.gains
    # s(0) = e_dot(0) + Kp e(0) + Ki * 0 with e_dot(0) = 0 (start at rest): |s(0)| / |e(0)| = Kp
    kp_err = 0.0
    for case in res["itae"]:
        e0 = np.abs(np.asarray(res["deviation"][case], dtype=float))
        moved = e0 > 0  # a coordinate that starts on the reference says nothing about Kp
        seen = res["sliding"][case]["s0"][moved] / e0[moved]
        kp_err = max([kp_err, *np.abs(seen / np.asarray(gains.kp)[moved] - 1.0)])
    nominal_robot = nom.plant.robot
    par = loops["fsmc-parametric"].plant.robot
    bodies = [("base", nominal_robot.base, par.base)] + [
        (f"link{i + 1}", a.body, b.body) for i, (a, b) in enumerate(zip(nominal_robot.links,
                                                                        par.links))]
    final = _final_pose(nom, res["stop"])
    e_matrix = np.column_stack([generalized_from_body_torque(final[3:5], v) for v in np.eye(3)])
    return {
        "n_coordinates": len(COORDINATES), "n_joints": nominal_robot.n_joints,
        "gravity": float(np.linalg.norm(RobotDynamics(nominal_robot).model.gravity.linear)),
        "gains": gain_facts(loops),
        "kp_from_runs": {"max_rel_error": _num(kp_err), "matches": bool(kp_err < 1e-9)},
        "trajectory": {"t0": float(nom.trajectory.t0), "tf": float(nom.trajectory.tf),
                       "duration": float(nom.trajectory.tf - nom.trajectory.t0)},
        "deviation": _nums(dev),
        "unit_counts": [[u, sum(1 for _ in grp)] for u, grp in groupby(COORDINATE_UNITS)],
        "deviation_same_in_all_runs": all(np.allclose(dev, d, rtol=1e-12, atol=1e-15)
                                          for d in res["deviation"].values()),
        "deviation_is_fitted": bool(np.allclose(dev, INITIAL_DEVIATION, rtol=1e-9, atol=1e-15)),
        "deviation_positive": bool(np.all(dev > 0)),
        "start_attitude_deg": _nums(np.asarray(nom.trajectory.q_start[3:6]) / DEG),
        "final_attitude_deg": _nums(final[3:6] / DEG),
        "torques_coincide_at_final_attitude": bool(np.allclose(e_matrix, np.eye(3),
                                                               atol=1e-12)),
        "disturbance_gain": float(loops["fsmc-disturbance"].disturbance.gain),
        "parametric_changes": [{"body": name, "mass": b.mass,
                                "mass_change_pct": 100.0 * (b.mass / a.mass - 1.0)}
                               for name, a, b in bodies if a != b],
        "controller_model_is_nominal": all(s.controller.model == nominal_robot
                                           for s in loops.values()),
    }


def fuzzy_facts(scn: ClosedLoop) -> dict:
    """The FSMC's fuzzy map: is it the identity on [-range, range], saturated outside?
    (``verdicts.fuzzy_identity``, which Fig. 3c's title states too.)"""
    fz = scn.controller.fuzzy
    v = verdicts.fuzzy_identity(fz)
    return {"n_sets": fz.n_sets, "input_range": fz.input_range,
            "output_range": fz.output_range, "is_partition": bool(fz.is_partition),
            "identity_error": v["identity_error"], "is_identity": v["is_identity"],
            "saturates": v["saturates"], "words": v["words"]}


def table4_facts(itae: dict) -> dict:
    """Per case: ours / Table 4 per column, its range, the columns within CLOSE."""
    out = {}
    for case in paper.PAPER_VARIANTS:
        r = np.asarray(itae[case]) / paper.table4(case)
        close = (r >= CLOSE[0]) & (r <= CLOSE[1])
        out[case] = {"ratio": _nums(r), **_range(r), "close": _cols(close),
                     "n_close": int(close.sum())}
    return out


def fsmc_better(table: dict) -> dict:
    """{condition: bool array}: FSMC ITAE < SMC ITAE per column."""
    return {c: np.asarray(table[f"fsmc-{c}"]) < np.asarray(table[f"smc-{c}"])
            for c in paper.CONDITIONS}


def headline_facts(itae: dict) -> dict:
    """The paper's headline, FSMC < SMC per column: ours and Table 4's, and the verdict:
    reproduced when ours holds in a majority of the columns of every condition, not reproduced
    when in none, partly otherwise."""
    ours = fsmc_better(itae)
    theirs = fsmc_better({c: paper.table4(c) for c in paper.PAPER_VARIANTS})
    majority = len(COORDINATES) // 2 + 1
    per = {cond: {"ours": [bool(v) for v in ours[cond]], "ours_count": int(ours[cond].sum()),
                  "paper": [bool(v) for v in theirs[cond]],
                  "paper_count": int(theirs[cond].sum())} for cond in paper.CONDITIONS}
    held = sum(per[c]["ours_count"] >= majority for c in paper.CONDITIONS)
    verdict = ("reproduced" if held == len(paper.CONDITIONS) else
               "not reproduced" if held == 0 else "partly reproduced")
    return {"conditions": per, "majority": majority, "verdict": verdict,
            "smc_smaller": {c: len(COORDINATES) - per[c]["ours_count"]
                            for c in paper.CONDITIONS}}


def fit_facts(res: dict, setup: dict) -> dict:
    """The FSMC-nominal row: K_i = ITAE_i / |dev_i|, the fit's rounding, the round ratios."""
    itae = np.asarray(res["itae"]["fsmc-nominal"])
    dev = np.abs(np.asarray(setup["deviation"]))
    t4 = paper.table4("fsmc-nominal")
    k = itae / np.maximum(dev, 1e-300)
    # the fit rounds each deviation to DIGITS significant digits: ITAE moves by up to half a
    # unit of the last digit relative to dev (Table 4's own digits are the fit's exact target)
    bound = 0.5 * 10.0 ** (np.floor(np.log10(np.maximum(dev, 1e-300))) - (DIGITS - 1)) / \
        np.maximum(dev, 1e-300)
    within = np.abs(itae / t4 - 1.0) <= bound + 1e-5  # + the fit's iteration residual
    guess = paper.GUESSED_DEVIATION
    groups = []
    for names in paper.GUESSED_GROUPS:
        idx = [COORDINATES.index(n) for n in names]
        ours = dev[idx] / dev[idx[0]]
        theirs = np.array([guess[n] for n in names]) / guess[names[0]]
        groups.append({"columns": list(names), "ratios": _nums(ours),
                       "guess_ratios": _nums(theirs),
                       "error": _num(np.max(np.abs(ours / theirs - 1.0)))})
    guessed = [COORDINATES.index(n) for n in guess]
    k_paper = t4[guessed] / np.array(list(guess.values()))
    round_ = all(g["error"] is not None and g["error"] < ROUND for g in groups)
    spread = float(k.max() / k.min() - 1.0) if k.min() > 0 else math.inf
    return {
        "horizon": STOP_TIME, "step": STEP, "digits": DIGITS,
        "same_horizon": bool(np.isclose(res["stop"], STOP_TIME) and np.isclose(res["step"], STEP)),
        "k": _nums(k), "k_median": _num(np.median(k)), "k_min": _num(k.min()),
        "k_max": _num(k.max()), "k_spread": _num(spread),
        "proportional": bool(spread < PROPORTIONAL),
        "rounding_bound": _nums(bound), "within_rounding": [bool(v) for v in within],
        "n_within_rounding": int(within.sum()),
        "groups": groups, "round": bool(round_),
        "guess_mm_deg": {n: float(v * (1e3 if COORDINATES.index(n) < 3 else 1 / DEG))
                         for n, v in guess.items()},
        "k_paper": _num(np.median(k_paper)),
        "k_paper_over_ours": _num(np.median(k_paper) / np.median(k) - 1.0),
    }


def sliding_facts(res: dict, loops: dict[str, ClosedLoop], fuzzy: dict) -> dict:
    """|s| in the nominal runs: its largest value, whether it ever exceeds |s(0)|, its largest
    one-sample rise, when it reaches 0 (FSMC against the exponential law's ln(1/tol)/(Ks + G))."""
    sl = res["sliding"]
    nominal = ("fsmc-nominal", "smc-nominal")
    s_max = max(float(np.max(sl[c]["s0"] * sl[c]["max_over_start"])) for c in nominal)
    gains = loops["fsmc-nominal"].controller.gains
    rate = np.asarray(gains.ks) + np.asarray(gains.g)
    reach = {c: (None if np.isnan(sl[c]["reach"]).any() else float(np.max(sl[c]["reach"])))
             for c in sl}
    dist_s = float(np.max(sl["fsmc-disturbance"]["s0"] * sl["fsmc-disturbance"]["max_over_start"]))
    return {
        "s0_max": float(max(np.max(sl[c]["s0"]) for c in nominal)),
        "nominal_max": s_max, "below_one": s_max < 1.0,
        "within_fuzzy_range": s_max <= fuzzy["input_range"],
        "disturbance_within_fuzzy_range": dist_s <= fuzzy["input_range"],
        "never_above_start": all(float(np.max(sl[c]["max_over_start"])) <= 1.0 + 1e-9
                                 for c in nominal),
        "fsmc_rise": float(np.max(sl["fsmc-nominal"]["rise"])),
        # non-increasing up to rounding: no one-sample rise above 1e-6 of the largest |s(0)|
        "fsmc_monotone": bool(np.max(sl["fsmc-nominal"]["rise"])
                              <= 1e-6 * np.max(sl["fsmc-nominal"]["s0"])),
        "smc_rise": float(np.max(sl["smc-nominal"]["rise"])),
        "g_h": float(np.max(gains.g) * res["step"]),
        "reach_tol": REACH_TOL, "reach": reach,
        "fsmc_expected_reach": float(np.max(np.log(1.0 / REACH_TOL) / rate)),
        # Fig. 9's verdict on its run: verdicts.sliding_convergence over the window
        "surfaces": {c: res["surfaces"][c] for c in nominal},
    }


def chattering_facts(res: dict) -> dict:
    """SMC / FSMC total variation per channel and condition, and the high-frequency shares."""
    out = {}
    for cond in paper.CONDITIONS:
        f, s = f"fsmc-{cond}", f"smc-{cond}"
        r = _ratio(res["tv"][s], res["tv"][f])
        out[cond] = {"ratio": _nums(r), **_range(r), "n_smc_larger": int(np.sum(r > 1.0)),
                     "hf_fsmc_max": float(np.max(res["hf"][f])),
                     "hf_smc_min": float(np.min(res["hf"][s]))}
    ratios = np.concatenate([np.asarray(res["tv"][f"smc-{c}"]) > np.asarray(res["tv"][f"fsmc-{c}"])
                             for c in paper.CONDITIONS])
    return {"conditions": out, "reproduced": bool(np.all(ratios)), "n_channels": len(CHANNELS),
            "hf_cutoff": HF_CUTOFF}


def steady_facts(res: dict, loops: dict[str, ClosedLoop]) -> dict:
    """Max |u| over the window against the paper's bounds, per case and channel group; what the
    FSMC's steady actuation is (share of the bound, of the disturbance amplitude), and the SMC's
    switching amplitude G_i H_ii at the final pose on the thrust channels."""
    cases = {}
    for case in paper.PAPER_VARIANTS:
        peak = dict(zip(CHANNELS, np.asarray(res["peak"][case], dtype=float)))
        bounds = res["bounds"][case]  # verdicts.actuation_bounds: Fig. 8's title too
        groups = {g["group"]: g["within_window"] for g in bounds["groups"]}
        share = max(peak[ch] / b for _, chs, b, _ in paper.STEADY_STATE_BOUNDS for ch in chs)
        cases[case] = {"within": all(groups.values()), "groups": groups,
                       "worst_share": float(share), "bounds": bounds}
    amp = np.abs(np.asarray(loops["fsmc-disturbance"].disturbance.amplitude, dtype=float))
    peak_d = np.asarray(res["peak"]["fsmc-disturbance"], dtype=float)
    over_amp = peak_d[amp > 0] / amp[amp > 0]
    nom = loops["smc-nominal"]
    h = RobotDynamics(nom.plant.robot).mass_matrix(_final_pose(nom, res["stop"]))
    g = np.asarray(nom.controller.gains.g, dtype=float)
    thrust = [CHANNELS.index(ch) for ch in paper.STEADY_STATE_BOUNDS[2][1]]
    fsmc = [c for c in paper.PAPER_VARIANTS if c.startswith("fsmc")]
    smc = [c for c in paper.PAPER_VARIANTS if c.startswith("smc")]
    return {
        "cases": cases,
        "fsmc_within": [c for c in fsmc if cases[c]["within"]],
        "smc_within": [c for c in smc if cases[c]["within"]],
        "fsmc_outside": [c for c in fsmc if not cases[c]["within"]],
        "fsmc_worst_share": max(cases[c]["worst_share"] for c in fsmc),
        "fsmc_nominal_worst_share": cases["fsmc-nominal"]["worst_share"],
        "disturbance_over_amplitude": _range(over_amp) if over_amp.size else None,
        "smc_switch_thrust": _nums(g[thrust] * np.diag(h)[thrust]),
        "smc_peak_thrust": _nums(np.asarray(res["peak"]["smc-nominal"])[thrust]),
    }


def convergence_facts(res: dict) -> dict:
    """max |e_i| over the window / |e_i(0)|, worst column, per case: it vanishes (< VANISH), a
    bounded residual remains (< 1), or it does not decrease."""
    cases = {}
    for case in paper.PAPER_VARIANTS:
        worst = float(np.max(res["settled"][case]))
        cases[case] = {"worst": worst, "category": ("vanishes" if worst < VANISH else
                                                     "bounded" if worst < 1.0 else "grows")}
    undisturbed = [c for c in paper.PAPER_VARIANTS if not c.endswith("disturbance")]
    disturbed = [c for c in paper.PAPER_VARIANTS if c.endswith("disturbance")]
    return {"cases": cases,
            "undisturbed_vanish": all(cases[c]["category"] == "vanishes" for c in undisturbed),
            "disturbed": sorted({cases[c]["category"] for c in disturbed})}


def _growth(table: dict, case: str, base: str) -> dict:
    g = np.asarray(table[case], dtype=float) / np.asarray(table[base], dtype=float)
    return {"ratio": _nums(g), **_range(g), "n_raised": int(np.sum(g > 1.0)),
            "argmax": COORDINATES[int(np.argmax(g))]}


def disturbance_facts(res: dict, loops: dict[str, ClosedLoop]) -> dict:
    """Disturbance against nominal: ITAE growth (ours, Table 4), where SMC changes by more than
    CHANGED, where max |H^-1 tau_d| over the window exceeds G, the lightest coordinate, the
    horizon dependence of the FSMC disturbance row."""
    itae, t4 = res["itae"], {c: paper.table4(c) for c in paper.PAPER_VARIANTS}
    scn = loops["fsmc-disturbance"]
    q = _final_pose(scn, res["stop"])
    dyn = RobotDynamics(scn.plant.robot)
    h = dyn.mass_matrix(q)
    ts = np.linspace(res["stop"] - float(res["window"]), res["stop"], DISTURBANCE_SAMPLES)
    a_d = np.max(np.abs([np.linalg.solve(h, generalized_force(q, scn.disturbance(t)))
                         for t in ts]), axis=0)
    g = np.asarray(scn.controller.gains.g, dtype=float)
    smc = _growth(itae, "smc-disturbance", "smc-nominal")
    changed = np.abs(np.asarray(smc["ratio"], dtype=float) - 1.0) > CHANGED
    exceeds = a_d > g
    fsmc = _growth(itae, "fsmc-disturbance", "fsmc-nominal")
    out = {"fsmc": fsmc, "paper": _growth(t4, "fsmc-disturbance", "fsmc-nominal"), "smc": smc,
           "smc_changed": _cols(changed),
           "a_d": _nums(a_d), "a_d_exceeds_g": _cols(exceeds),
           "a_d_max_elsewhere": _num(np.max(a_d[~exceeds])) if (~exceeds).any() else None,
           "same_columns": bool(np.array_equal(changed, exceeds)),
           "lightest": COORDINATES[int(np.argmin(np.diag(h)))],
           "lightest_h": float(np.min(np.diag(h))),
           "lightest_h_unit": "kg" if int(np.argmin(np.diag(h))) < 3 else "kg m²",
           "itae20_over_30": None, "exponent": None}
    out["same_argmax"] = fsmc["argmax"] == out["paper"]["argmax"]
    i20 = res["itae20"]["fsmc-disturbance"]
    if i20 is not None:
        r = np.asarray(i20) / np.asarray(itae["fsmc-disturbance"])
        out["itae20_over_30"] = float(np.median(r))
        out["exponent"] = float(np.median(np.log(1.0 / r) / np.log(res["stop"] / ITAE_20)))
    return out


def nominal_comparison_facts(itae: dict) -> dict:
    """SMC / FSMC in the nominal case, ours and Table 4's; where the paper's SMC is better,
    how close our SMC entry is to the paper's (|ours / paper - 1|)."""
    ours = np.asarray(itae["smc-nominal"]) / np.asarray(itae["fsmc-nominal"])
    theirs = paper.table4("smc-nominal") / paper.table4("fsmc-nominal")
    larger = theirs > 1.0
    ratio = np.asarray(itae["smc-nominal"]) / paper.table4("smc-nominal")
    return {"ours": _range(ours), "paper_larger_count": int(larger.sum()),
            "paper_larger": _range(theirs[larger]) if larger.any() else None,
            "paper_smc_better": _cols(~larger),
            "agreement_there": _nums(np.abs(ratio[~larger] - 1.0))}


def parametric_facts(itae: dict) -> dict:
    """Parametric against nominal (FSMC), ours and Table 4's, and Table 4's last column."""
    t4 = {c: paper.table4(c) for c in paper.PAPER_VARIANTS}
    ours = _growth(itae, "fsmc-parametric", "fsmc-nominal")
    return {"ours": ours,
            "max_change": _num(np.max(np.abs(np.asarray(ours["ratio"], dtype=float) - 1.0))),
            "paper": _growth(t4, "fsmc-parametric", "fsmc-nominal"),
            "last_column": COORDINATES[-1],
            "paper_last": float(t4["fsmc-parametric"][-1]),
            "paper_last_nominal": float(t4["fsmc-nominal"][-1]),
            "ours_last": float(itae["fsmc-parametric"][-1])}


def horizon_sensitivity_facts(res: dict) -> dict:
    """Median ITAE over [0, 20 s] / over [0, T] per case, and its minimum without disturbance."""
    if not all(v is not None for v in res["itae20"].values()):
        return {"available": False}
    ratio = {c: np.asarray(res["itae20"][c]) / np.asarray(res["itae"][c])
             for c in paper.PAPER_VARIANTS}
    med = {c: float(np.median(r)) for c, r in ratio.items()}
    # the largest change |1 - ITAE(20) / ITAE(T)| over every column of every undisturbed row,
    # and where it is (the report's "at most"), besides the median change of those rows
    undisturbed = [c for c in paper.PAPER_VARIANTS if not c.endswith("disturbance")]
    change = {c: np.abs(1.0 - ratio[c]) for c in undisturbed}
    case = max(undisturbed, key=lambda c: float(np.max(change[c])))
    column = COORDINATES[int(np.argmax(change[case]))]
    return {"available": True, "median": med,
            "undisturbed_min": min(med[c] for c in undisturbed),
            "undisturbed_max_change": float(np.max(change[case])),
            "undisturbed_max_change_at": {"case": case, "column": column},
            "undisturbed_median_change": float(np.median(np.concatenate(list(change.values()))))}


def study_facts(res: dict, loops: dict[str, ClosedLoop], run: dict) -> dict:
    """Every fact of the report (module docstring); ``loops`` = {case: the ClosedLoop the
    case ran}, ``run`` = how it ran (``run_facts``)."""
    setup = setup_facts(res, loops)
    fuzzy = fuzzy_facts(loops["fsmc-nominal"])
    return {
        "cases": list(paper.PAPER_VARIANTS), "conditions": list(paper.CONDITIONS),
        "thresholds": {"close": CLOSE_FACTOR - 1.0, "vanish": VANISH, "changed": CHANGED,
                       "proportional": PROPORTIONAL, "round": ROUND},
        "columns": list(COORDINATES), "channels": list(CHANNELS),
        "run": run_facts(run, res), "horizon": horizon_facts(res), "setup": setup,
        "fuzzy": fuzzy, "table4": table4_facts(res["itae"]),
        "headline": headline_facts(res["itae"]), "fit": fit_facts(res, setup),
        "nominal": nominal_comparison_facts(res["itae"]),
        "sliding": sliding_facts(res, loops, fuzzy),
        "chattering": chattering_facts(res), "steady": steady_facts(res, loops),
        "convergence": convergence_facts(res),
        "disturbance": disturbance_facts(res, loops),
        "parametric": parametric_facts(res["itae"]),
        "horizon_sensitivity": horizon_sensitivity_facts(res),
    }
