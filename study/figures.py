"""The paper's figures (Fig. 3c, 6-11) drawn from the study's recorded runs.

Each function takes the loaded runs, ``{case: {column: array}}`` (``cosim.recorder.read_csv``),
writes one PNG atomically (temporary file + rename) and returns its path. Angles are plotted in
rad, as the paper's Table 4 states them; positions in m, forces in N, torques in N m.
"""
from __future__ import annotations

import functools
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from spacerobot import robot  # noqa: E402
from spacerobot.config import CHANNELS, COORDINATES  # noqa: E402
from spacerobot.fuzzy import LABELS, FuzzyMap  # noqa: E402
from spacerobot.kinematics import end_effector_position  # noqa: E402

from . import paper, verdicts  # noqa: E402

SYMBOL = {"x": "x", "y": "y", "z": "z", "phi": r"$\phi$", "theta": r"$\theta$",
          "psi": r"$\psi$", "th1": r"$\theta_1$", "th2": r"$\theta_2$", "th3": r"$\theta_3$"}
CHANNEL_LABEL = {"force_x": "$F_x$", "force_y": "$F_y$", "force_z": "$F_z$",
                 "torque_x": r"$\tau_{bx}$", "torque_y": r"$\tau_{by}$",
                 "torque_z": r"$\tau_{bz}$", "tau1": r"$\tau_1$", "tau2": r"$\tau_2$",
                 "tau3": r"$\tau_3$"}
GROUPS = {"position": ("x", "y", "z"), "attitude": ("phi", "theta", "psi"),
          "joints": ("th1", "th2", "th3")}
COLORS = ("tab:blue", "tab:orange", "tab:green")
DPI = 110


def _save(fig, out: Path) -> Path:
    """Write ``fig`` to ``out`` atomically and close it (tests/test_figures.py checks every
    figure's texts and labels here, before it is written)."""
    out = Path(out)
    tmp = out.with_name(out.stem + ".tmp.png")
    # zlib level 1 instead of Pillow's 6: a fifth of the encoding time for files ~1.3x larger
    fig.savefig(tmp, dpi=DPI, pil_kwargs={"compress_level": 1})
    plt.close(fig)
    os.replace(tmp, out)
    return out


def _binned(y: np.ndarray, bins: int) -> tuple[int, np.ndarray] | None:
    """(n, the first ``bins * n`` samples of ``y`` as ``bins`` rows of n consecutive ones), or
    None if a bin would hold fewer than 4 samples (then decimating gains nothing)."""
    n = len(y) // bins
    return None if n < 4 else (n, y[:n * bins].reshape(bins, n))


def envelope(x: np.ndarray, y: np.ndarray, bins: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """Min-max decimation for drawing: per bin of consecutive samples its min and its max, in
    time order. At figure resolution (a bin is narrower than a pixel) a chattering signal
    looks the same as with every sample, and draws 10x faster."""
    binned = _binned(y, bins)
    if binned is None:
        return x, y
    n, yb = binned
    m = n * bins
    lo, hi = yb.argmin(axis=1), yb.argmax(axis=1)
    first, second = np.minimum(lo, hi), np.maximum(lo, hi)
    base = np.arange(bins) * n
    idx = np.column_stack((base + first, base + second)).ravel()
    idx = np.concatenate((idx, np.arange(m, len(x))))
    return x[idx], y[idx]


def _plot(ax, t: np.ndarray, y: np.ndarray, *args, semilogy: bool = False, **kw):
    """``ax.plot`` (or ``ax.semilogy``) of a whole time series through its ``envelope``: every
    pixel column shows the same extremes, and matplotlib's line drawing, ``loc="best"`` legends
    and layout then handle ~3000 vertices instead of the run's 30 001."""
    return (ax.semilogy if semilogy else ax.plot)(*envelope(t, y), *args, **kw)


def _band(ax, t: np.ndarray, y: np.ndarray, bins: int = 1500, **kw):
    """A chattering signal as the filled band between the per-bin min and max of ``envelope``'s
    bins: at figure resolution the same picture as its zigzag line (every bin spans the band),
    without stroking 3000 segments across it, which took Agg most of Fig. 11."""
    binned = _binned(y, bins)
    if binned is None:
        return ax.plot(t, y, **kw)
    n, yb = binned
    m = n * bins
    return ax.fill_between(np.concatenate((t[:m:n], t[m:])),
                           np.concatenate((yb.min(axis=1), y[m:])),
                           np.concatenate((yb.max(axis=1), y[m:])), **kw)


def _layout(fig, **margins) -> None:
    """Fixed subplot margins (fractions of the figure) instead of ``fig.tight_layout()``: the
    values it computes for these figures, plus slack for wider tick labels. tight_layout lays
    out every text an extra time and was 40 % of the drawing time."""
    fig.subplots_adjust(**margins)


def _finish(ax, ylabel: str, xlabel: str = "time t [s]", legend: bool = True):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=8, loc="best")


S_UNIT = "m/s or rad/s"


def fig3c_fuzzy_map(out: Path, fmap: FuzzyMap | None = None) -> Path:
    """Fig. 3: input sets, output singletons and the overall input-output curve, with sgn. The
    verdict on the curve (identity? saturated?) is ``verdicts.fuzzy_identity`` of the map."""
    fmap = fmap or FuzzyMap()
    s = np.linspace(-1.6 * fmap.input_range, 1.6 * fmap.input_range, 1601)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.6))
    mu = fmap.memberships(s)
    for k, label in enumerate(LABELS):
        axes[0].plot(s, mu[:, k], label=label)
    axes[0].set_title("(a) input membership functions of s")
    _finish(axes[0], "membership degree [-]", f"sliding surface s [{S_UNIT}]")
    axes[1].stem(fmap.output_centres, np.ones(7), basefmt=" ")
    for c, label in zip(fmap.output_centres, LABELS):
        axes[1].annotate(label, (c, 1.02), ha="center", fontsize=8)
    axes[1].set_ylim(0, 1.15)
    axes[1].set_title(r"(b) output singletons of $\Delta u$")
    _finish(axes[1], "membership degree [-]", rf"fuzzy output $\Delta u$ [{S_UNIT}]",
            legend=False)
    axes[2].plot(s, fmap(s), lw=2.2, label=r"fuzzy map $\Delta u(s)$")
    axes[2].plot(s, s, "k:", lw=1, label="identity $s$")
    axes[2].plot(s, np.sign(s), "r--", lw=1, label="sgn(s) (SMC)")
    axes[2].set_title("(c) overall curve:\n" + verdicts.fuzzy_identity(fmap)["words"],
                      fontsize=11)
    _finish(axes[2], rf"$\Delta u$ [{S_UNIT}]", f"sliding surface s [{S_UNIT}]")
    fig.suptitle(f"Fig. 3 - fuzzy logic controller of the FSMC ({fmap.n_sets} triangular sets, "
                 f"half-width {fmap.width:.4g}, singletons, weighted average)")
    _layout(fig, left=0.050, right=0.989, bottom=0.125, top=0.800, wspace=0.22, hspace=0.20)
    return _save(fig, out)


def _q(data, prefix, names):
    return [data[f"{prefix}.{n}"] for n in names]


def fig6_desired(data: dict, out: Path, t0: float = 0.0, tf: float = 20.0) -> Path:
    """Fig. 6: desired base position and attitude, desired joint angles (quintic from t0 to
    tf, the trajectory the run used: ``study.facts`` setup.trajectory)."""
    t = data["time"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, (group, names), unit in zip(axes, GROUPS.items(), ("m", "rad", "rad")):
        for n, c in zip(names, COLORS):
            _plot(ax, t, data[f"Trajectory.q_des.{n}"], color=c, label=f"{SYMBOL[n]} desired")
        ax.axvline(tf, color="grey", lw=0.8, ls=":")
        _finish(ax, f"desired {group} [{unit}]")
    axes[0].set_title("(a) desired base position")
    axes[1].set_title("(b) desired base attitude (roll, pitch, yaw)")
    axes[2].set_title("(c) desired joint angles")
    fig.suptitle(f"Fig. 6 - desired trajectories: fifth-order polynomials, t0 = {t0:g} s, "
                 f"tf = {tf:g} s (dotted), then hold")
    _layout(fig, left=0.055, right=0.990, bottom=0.139, top=0.837, wspace=0.22, hspace=0.20)
    return _save(fig, out)


def desired_end_effector(data: dict) -> np.ndarray:
    """End-effector path of the desired coordinates (nominal robot, m), every stride-th sample,
    and the stride."""
    desc = robot.nominal()
    q_des = np.column_stack(_q(data, "Trajectory.q_des", COORDINATES))
    stride = max(1, len(q_des) // 1500)
    return np.array([end_effector_position(desc, q) for q in q_des[::stride]]), stride


def fig7_tracking(data: dict, out: Path, case: str) -> Path:
    """Fig. 7: tracking of joints, base position, base attitude; 3D end-effector path."""
    t = data["time"]
    fig = plt.figure(figsize=(14, 10))
    panels = (("joints", "(a) joint angles", "rad"), ("position", "(b) base position", "m"),
              ("attitude", "(c) base attitude", "rad"))
    for i, (group, title, unit) in enumerate(panels):
        ax = fig.add_subplot(2, 2, i + 1)
        for n, c in zip(GROUPS[group], COLORS):
            _plot(ax, t, data[f"Trajectory.q_des.{n}"], color=c, ls="--", lw=1,
                    label=f"{SYMBOL[n]} desired")
            _plot(ax, t, data[f"Plant.q.{n}"], color=c, lw=1.6, label=f"{SYMBOL[n]} actual")
        ax.set_title(title)
        _finish(ax, f"{group} [{unit}]")
        ax.legend(fontsize=7, ncol=3, loc="best")
    ax = fig.add_subplot(2, 2, 4, projection="3d")
    ee_des, stride = desired_end_effector(data)
    ax.plot(*ee_des.T, "k--", lw=1, label="desired (FK of q_des)")
    ax.plot(data["Plant.ee.x"][::stride], data["Plant.ee.y"][::stride],
            data["Plant.ee.z"][::stride], "tab:red", lw=1.5,
            label="actual")
    ax.scatter(*ee_des[0], color="k", s=15)
    ax.text(*ee_des[0], " start", fontsize=8)
    ax.scatter(*ee_des[-1], color="k", s=15)
    ax.text(*ee_des[-1], " end", fontsize=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("(d) end-effector path, inertial frame")
    ax.legend(fontsize=8)
    fig.suptitle(f"Fig. 7 - trajectory tracking from the initial deviation ({case})")
    _layout(fig, left=0.060, right=0.989, bottom=0.059, top=0.932, wspace=0.16, hspace=0.20)
    return _save(fig, out)


def _bound_of(channel: str) -> float:
    for _, channels, bound, _ in paper.STEADY_STATE_BOUNDS:
        if channel in channels:
            return bound
    raise KeyError(channel)


def fig8_actuation(data: dict, out: Path, case: str, window: float = 10.0) -> Path:
    """Fig. 8: joint torques, base thrust, base torques; full range and zoom on the bounds. The
    title's verdict is ``verdicts.actuation_bounds`` of the run (steady state: the last
    ``window`` s), the one the report states."""
    t = data["time"]
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5), sharex=True)
    panels = ((("tau1", "tau2", "tau3"), "joint torques", "N m"),
              (("force_x", "force_y", "force_z"), "base thrust (inertial)", "N"),
              (("torque_x", "torque_y", "torque_z"), "base torques (body frame)", "N m"))
    for col, (channels, title, unit) in enumerate(panels):
        bound = _bound_of(channels[0])
        for row in range(2):
            ax = axes[row, col]
            for ch, c in zip(channels, COLORS):
                _plot(ax, t, data[f"Controller.u.{ch}"], color=c, lw=1.1, label=CHANNEL_LABEL[ch])
            for sgn in (1, -1):
                ax.axhline(sgn * bound, color="k", ls="--", lw=0.8,
                           label=f"paper bound +-{bound:g} {unit}" if sgn > 0 else None)
            label = "abcdef"[3 * row + col]
            if row == 1:
                ax.set_ylim(-1.6 * bound, 1.6 * bound)
                ax.set_title(f"({label}) {title}: zoom, +-{bound:g} {unit}")
                _finish(ax, f"{title.split(' (')[0]} [{unit}]", legend=False)
            else:
                ax.set_title(f"({label}) {title}: full range")
                _finish(ax, f"{title.split(' (')[0]} [{unit}]", xlabel="")
    verdict = verdicts.actuation_bounds(t, np.column_stack(
        [data[f"Controller.u.{ch}"] for ch in CHANNELS]), window)
    fig.suptitle(f"Fig. 8 - actuation ({case}): {verdict['words']}")
    _layout(fig, left=0.056, right=0.990, bottom=0.078, top=0.909, wspace=0.24, hspace=0.16)
    return _save(fig, out)


def fig9_sliding(data: dict, out: Path, case: str, window: float = 10.0) -> Path:
    """Fig. 9: sliding surfaces of base position and attitude, and of the joints. The title's
    verdict is ``verdicts.sliding_convergence`` of the run (over the last ``window`` s), which
    also says when the log axis floors values."""
    t = data["time"]
    fig, axes = plt.subplots(2, 2, figsize=(13, 7.5), sharex=True)
    groups = ((GROUPS["position"] + GROUPS["attitude"], "base position and attitude"),
              (GROUPS["joints"], "manipulator joints"))
    colors = COLORS + ("tab:red", "tab:purple", "tab:brown")
    floor = verdicts.LOG_FLOOR
    for col, (names, title) in enumerate(groups):
        for n, c in zip(names, colors):
            s = data[f"Controller.s.{n}"]
            _plot(axes[0, col], t, s, color=c, lw=1.2, label=f"$s$ of {SYMBOL[n]}")
            _plot(axes[1, col], t, np.maximum(np.abs(s), floor), color=c, lw=1.0, semilogy=True,
                  label=f"$|s|$ of {SYMBOL[n]}")
        axes[0, col].set_title(f"({'ab'[col]}) {title}: s = de/dt + Kp e + Ki int e")
        _finish(axes[0, col], f"s [{S_UNIT}]", xlabel="")
        axes[1, col].set_title(f"({'cd'[col]}) {title}: |s|, log scale")
        _finish(axes[1, col], f"|s| [{S_UNIT}]")
    verdict = verdicts.sliding_convergence(
        t, np.column_stack([data[f"Controller.s.{n}"] for n in COORDINATES]), window)
    note = f"; {verdict['floor_words']}" if verdict["floor_words"] else ""
    fig.suptitle(f"Fig. 9 - sliding surfaces ({case}): {verdict['words']}{note}")
    _layout(fig, left=0.071, right=0.988, bottom=0.078, top=0.909, wspace=0.19, hspace=0.16)
    return _save(fig, out)


def fig10_disturbance(data: dict, out: Path, case: str, other: dict | None = None,
                      other_case: str | None = None) -> Path:
    """Fig. 10: errors and actuation with the disturbance (``other``: dashed comparison)."""
    t = data["time"]
    fig, axes = plt.subplots(2, 3, figsize=(15, 8), sharex=True)
    panels = ((GROUPS["joints"], "(a) joint angle errors", "rad"),
              (GROUPS["position"], "(b) base position errors", "m"),
              (GROUPS["attitude"], "(c) base attitude errors", "rad"))
    for ax, (names, title, unit) in zip(axes[0], panels):
        for n, c in zip(names, COLORS):
            e = data[f"Trajectory.q_des.{n}"] - data[f"Plant.q.{n}"]
            _plot(ax, t, e, color=c, lw=1.3, label=f"$e$ {SYMBOL[n]} {case.split('-')[0].upper()}")
            if other is not None:
                e2 = other[f"Trajectory.q_des.{n}"] - other[f"Plant.q.{n}"]
                _plot(ax, t, e2, color=c, lw=0.9, ls="--",
                        label=f"$e$ {SYMBOL[n]} {other_case.split('-')[0].upper()}")
        ax.set_title(title)
        _finish(ax, f"error q_des - q [{unit}]", xlabel="")
        ax.legend(fontsize=7, ncol=2)
    panels = ((("tau1", "tau2", "tau3"), "(d) joint torques", "N m"),
              (("force_x", "force_y", "force_z"), "(e) base thrust", "N"),
              (("torque_x", "torque_y", "torque_z"), "(f) base torques", "N m"))
    for ax, (channels, title, unit) in zip(axes[1], panels):
        bound = _bound_of(channels[0])
        for ch, c in zip(channels, COLORS):
            _plot(ax, t, data[f"Controller.u.{ch}"], color=c, lw=1.1, label=CHANNEL_LABEL[ch])
        ax.axhline(bound, color="k", ls="--", lw=0.8, label=f"paper bound +-{bound:g}")
        ax.axhline(-bound, color="k", ls="--", lw=0.8)
        ax.set_ylim(-2.0 * bound, 2.0 * bound)
        ax.set_title(f"{title} ({case.split('-')[0].upper()}), zoom")
        _finish(ax, f"{title[4:]} [{unit}]")
    fig.suptitle(f"Fig. 10 - tracking errors and actuation with the external disturbance ({case}"
                 + (f"; dashed: {other_case}" if other is not None else "") + ")")
    _layout(fig, left=0.062, right=0.990, bottom=0.073, top=0.915, wspace=0.27, hspace=0.16)
    return _save(fig, out)


def fig11_fsmc_vs_smc(fsmc: dict, smc: dict, out: Path, condition: str,
                      zoom: tuple[float, float] | None = None) -> Path:
    """Fig. 11: every actuation channel, FSMC against SMC (SMC drawn first, behind). The y
    range of each panel is fitted to t >= 2 s (``verdicts.y_range``); the title says the
    transient is clipped only where it is, with its largest |u|."""
    t = fsmc["time"]
    fig, axes = plt.subplots(3, 3, figsize=(15, 9.5), sharex=True)
    units = {"force": "N", "torque": "N m", "tau": "N m"}
    keep = t >= (zoom[0] if zoom else t[0])
    keep &= t <= (zoom[1] if zoom else t[-1])
    fit_from = min(2.0, t[-1] / 2)
    clipped = []
    for k, (ax, ch) in enumerate(zip(axes.T.flat, CHANNELS)):
        unit = units[ch.split("_")[0].rstrip("123")]
        us, uf = smc[f"Controller.u.{ch}"], fsmc[f"Controller.u.{ch}"]
        x = (t - zoom[0]) * 1e3 if zoom else t
        smc_style = dict(color="tab:red", lw=0.5, alpha=0.7, label="SMC (sgn)")
        if zoom:
            ax.plot(x[keep], us[keep], drawstyle="steps-post", marker=".", ms=3, **smc_style)
        else:
            _band(ax, x[keep], us[keep], **smc_style)
        xf, yf = (x[keep], uf[keep]) if zoom else envelope(x[keep], uf[keep])
        ax.plot(xf, yf, color="tab:blue", lw=1.6, label="FSMC (fuzzy)",
                **({"drawstyle": "steps-post"} if zoom else {}))
        yr = verdicts.y_range(t, (us, uf), keep, fit_from)
        clipped += [ch] if yr["clipped"] else []
        ax.set_ylim(-yr["lim"], yr["lim"])
        ax.set_title(f"{CHANNEL_LABEL[ch]} ({ch})")
        xlabel = f"time t - {zoom[0]:g} s [ms]" if zoom else "time t [s]"
        _finish(ax, f"{CHANNEL_LABEL[ch]} [{unit}]", xlabel=xlabel if k % 3 == 2 else "",
                legend=False)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    span = f", t in [{zoom[0]:g}, {zoom[1]:g}] s" if zoom else ""
    note = (f"; y range fitted to t >= {fit_from:g} s, the transient before is clipped "
            f"({len(clipped)}/{len(CHANNELS)} channels)" if clipped else "")
    fig.suptitle(f"Fig. 11 - control signals, FSMC against SMC ({condition}{span}){note}")
    _layout(fig, left=0.054, right=0.990, bottom=0.062, top=0.928, wspace=0.21, hspace=0.18)
    return _save(fig, out)


# -- all figures of the study ----------------------------------------------------------------
def _figure_jobs(runs: dict, out: Path, window: float, trajectory: tuple[float, float]) -> dict:
    """Every figure of the report as (function, args), so they can be drawn in parallel; the
    slowest first (as measured: Fig. 10 0.6 s, Fig. 6 0.25 s)."""
    nominal = runs["fsmc-nominal"]
    stop = nominal["time"][-1]
    zoom = (min(10.0, stop / 2), min(10.0, stop / 2) + 20 * (nominal["time"][1] - nominal["time"][0]))
    return {
        "fig10": (fig10_disturbance, runs["fsmc-disturbance"], out / "fig10_disturbance.png",
                  "fsmc-disturbance", runs["smc-disturbance"], "smc-disturbance"),
        "fig11zoom": (functools.partial(fig11_fsmc_vs_smc, zoom=zoom), nominal,
                      runs["smc-nominal"], out / "fig11_fsmc_vs_smc_zoom.png", "nominal"),
        "fig7": (fig7_tracking, nominal, out / "fig7_tracking.png", "fsmc-nominal"),
        "fig11": (fig11_fsmc_vs_smc, nominal, runs["smc-nominal"],
                  out / "fig11_fsmc_vs_smc.png", "nominal"),
        "fig8": (functools.partial(fig8_actuation, window=window), nominal,
                 out / "fig8_actuation.png", "fsmc-nominal"),
        "fig9": (functools.partial(fig9_sliding, window=window), nominal,
                 out / "fig9_sliding.png", "fsmc-nominal"),
        "fig3c": (fig3c_fuzzy_map, out / "fig3c_fuzzy_map.png"),
        "fig6": (functools.partial(fig6_desired, t0=trajectory[0], tf=trajectory[1]), nominal,
                 out / "fig6_desired.png"),
    }


_FIGURES: dict = {}  # the jobs, inherited by forked workers (no pickling of the runs)


def _draw(name: str) -> Path:
    f, *args = _FIGURES[name]
    return f(*args)


def register(runs: dict, out: Path, window: float = 10.0,
             trajectory: tuple[float, float] = (0.0, 20.0)) -> list[str]:
    """Make the figures of the loaded runs ``{case: {column: array}}`` (into ``out``) the jobs
    that processes forked from now on inherit; return their names, the slowest first. Call
    before the pool that draws them (``submit``) forks its workers. ``window``: the
    steady-state window (s) of the verdicts of Fig. 8 and 9; ``trajectory``: (t0, tf) of the
    manoeuvre (s), drawn in Fig. 6."""
    _FIGURES.clear()
    _FIGURES.update(_figure_jobs(runs, out, window, trajectory))
    return list(_FIGURES)


def submit(pool, names: list[str]) -> dict:
    """Draw the registered figures ``names`` on ``pool`` (a fork-based Executor whose workers
    were forked after ``register``; None: here, now); ``{name: Future or path}``."""
    return {n: _draw(n) if pool is None else pool.submit(_draw, n) for n in names}


def main(argv=None) -> int:
    """``python -m study.figures RUN.csv [--out RUN.png]``: Fig. 7 (tracking) of one recorded run
    of the master (needs the Plant and Trajectory outputs recorded)."""
    import argparse

    from cosim.recorder import read_csv

    parser = argparse.ArgumentParser(prog="python -m study.figures", description=main.__doc__)
    parser.add_argument("csv", type=Path, help="a run recorded by `python -m cosim run`")
    parser.add_argument("--out", type=Path, help="PNG to write (default: beside the CSV)")
    args = parser.parse_args(argv)
    png = fig7_tracking(read_csv(args.csv), args.out or args.csv.with_suffix(".png"),
                        args.csv.stem)
    print(f"figure -> {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
