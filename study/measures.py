"""The study's measures of a co-simulation result: the generic signal measures of
``campaigns.metrics`` (ITAE, chattering) and the steady-state peak, applied to its columns."""
from __future__ import annotations

import numpy as np

# The generic measures live with the campaigns engine, which uses them too; re-exported here.
from campaigns.metrics import high_frequency_share, itae, total_variation_rate, window
from spacerobot.config import CHANNELS, COORDINATES

__all__ = ["control", "high_frequency_share", "itae", "steady_state_peak", "total_variation_rate",
           "tracking_error", "window"]


def tracking_error(data: dict) -> np.ndarray:
    """e = q_des - q of a co-simulation result, shape (N, 9), paper order."""
    return np.column_stack([data[f"Trajectory.q_des.{c}"] - data[f"Plant.q.{c}"]
                            for c in COORDINATES])


def control(data: dict) -> np.ndarray:
    """Actuation u of a co-simulation result, shape (N, 9), channel order."""
    return np.column_stack([data[f"Controller.u.{c}"] for c in CHANNELS])


def steady_state_peak(t, u, last: float = 10.0) -> np.ndarray:
    """max |u| over the last ``last`` seconds, per column."""
    return np.max(np.abs(np.asarray(u)[window(t, last)]), axis=0)
