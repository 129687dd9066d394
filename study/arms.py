"""Per-arm results of a robot with several arms (the dual-arm examples of ``study.example``).

For each run (one per law) and each arm: the ITAE and the largest final error of the arm's
joints, its end-effector path (the Plant's ``ee.<arm>.*`` outputs), and the base's reaction
(the largest excursion of the base's position and attitude). Every number in the lines written
is computed here from the recorded columns.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from campaigns.metrics import itae

XYZ = ("x", "y", "z")
ATTITUDE = ("phi", "theta", "psi")


def arm_joints(desc) -> dict[str, list]:
    """``{arm name: its coordinates}`` (``spacerobot.robot.Coordinate``), in file order."""
    coords = desc.coordinates()[6:]
    out, first = {}, 0
    for arm in desc.chains():
        out[arm.name] = list(coords[first:first + arm.links])
        first += arm.links
    return out


def arm_facts(desc, results: dict) -> dict:
    """``{case: {"arms": {arm: {"itae", "final"}}, "base": {"position", "attitude"}}}``: per
    arm the ITAE of each joint (rad s^2 or m s^2) and the largest final |error|; the base's
    largest deviation from its desired trajectory, |x, y, z| (m) and |phi, theta, psi| (rad),
    over the run: the reaction to the arms' motion that the base's actuation did not cancel."""
    facts = {}
    for case, r in results.items():
        arms = {}
        for arm, coords in arm_joints(desc).items():
            e = np.column_stack([r[f"Trajectory.q_des.{c.name}"] - r[f"Plant.q.{c.name}"]
                                 for c in coords])
            arms[arm] = {"itae": itae(r["time"], e), "final": float(np.max(np.abs(e[-1])))}
        def largest(a):
            return float(np.max(np.abs(r[f"Plant.q.{a}"] - r[f"Trajectory.q_des.{a}"])))

        base = {"position": [largest(a) for a in XYZ], "attitude": [largest(a) for a in ATTITUDE]}
        facts[case] = {"arms": arms, "base": base}
    return facts


def path_figure(desc, results: dict, out: Path) -> Path:
    """``out``: each arm's end-effector path (x-y and x-z views, m), one line per law."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for (ax, (i, j)) in zip(axes, ((0, 1), (0, 2))):
        for arm in arm_joints(desc):
            for style, (case, r) in zip(("-", "--", ":"), results.items()):
                p = [r[f"Plant.ee.{arm}.{a}"] for a in XYZ]
                ax.plot(p[i], p[j], style, lw=1.2, label=f"{arm}, {case.upper()}")
                ax.plot(p[i][0], p[j][0], "k.", ms=5)
        ax.set_xlabel(f"{XYZ[i]} [m]")
        ax.set_ylabel(f"{XYZ[j]} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].set_title("end-effector paths, x-y (dot: start)", fontsize=9)
    axes[1].set_title("end-effector paths, x-z", fontsize=9)
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    from .figures import _save  # tests/test_figures.py checks every figure there

    return _save(fig, out)


def report_lines(desc, results: dict, out: Path) -> list[str]:
    """The report's per-arm section (markdown lines) and its figure ``out/arms.png``."""
    facts = arm_facts(desc, results)
    png = path_figure(desc, results, out / "arms.png")
    lines = ["## Per arm", "", "| run | arm | largest final error [rad or m] | ITAE, sum over "
             "its joints [rad s² or m s²] |",
             "|---|---|---|---|"]
    for case, f in facts.items():
        for arm, a in f["arms"].items():
            lines.append(f"| {case} | {arm} | {a['final']:.3g} | {a['itae'].sum():.4g} |")
    lines += ["", "The base's reaction: its largest deviation from its desired trajectory over "
              "the run (the base is actuated; this is what its control did not cancel):", "",
              "| run | max abs x, y, z [m] | max abs phi, theta, psi [rad] |", "|---|---|---|"]
    for case, f in facts.items():
        b = f["base"]
        lines.append(f"| {case} | {', '.join(f'{v:.3g}' for v in b['position'])} | "
                     f"{', '.join(f'{v:.3g}' for v in b['attitude'])} |")
    lines += ["", f"![end-effector paths]({png.name})", ""]
    return lines
