"""Tracking plot of one run (the paper's Fig. 7 style), from a recorded CSV."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from spacerobot.config import COORDINATES, COORDINATE_UNITS  # noqa: E402

from .recorder import read_csv  # noqa: E402


def tracking_figure(csv: Path | str, out: Path | str, title: str) -> Path:
    """Plot each coordinate of the plant against the desired trajectory; save a PNG."""
    data = read_csv(csv)
    t = data["time"]
    fig, axes = plt.subplots(3, 3, figsize=(12, 8), sharex=True)
    for ax, name, unit in zip(axes.flat, COORDINATES, COORDINATE_UNITS):
        scale, shown = (180 / np.pi, "deg") if unit == "rad" else (1.0, unit)
        ax.plot(t, scale * data[f"Trajectory.q_des.{name}"], "k--", lw=1, label="desired")
        ax.plot(t, scale * data[f"Plant.q.{name}"], lw=1.2, label="actual")
        ax.set_title(name)
        ax.set_ylabel(shown)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes.flat[0].legend()
    fig.suptitle(title)
    fig.tight_layout()
    out = Path(out)
    tmp = out.with_name(out.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out
