"""The study's measures of a co-simulation result: the signal measures of
``spacerobot.metrics`` (ITAE, steady-state peak, chattering) applied to its columns."""
from __future__ import annotations

import numpy as np

from spacerobot.config import CHANNELS, COORDINATES
from spacerobot.metrics import (high_frequency_share, itae, steady_state_peak,  # noqa: F401
                                total_variation_rate, window)


def tracking_error(data: dict) -> np.ndarray:
    """e = q_des - q of a co-simulation result, shape (N, 9), paper order."""
    return np.column_stack([data[f"Trajectory.q_des.{c}"] - data[f"Plant.q.{c}"]
                            for c in COORDINATES])


def control(data: dict) -> np.ndarray:
    """Actuation u of a co-simulation result, shape (N, 9), channel order."""
    return np.column_stack([data[f"Controller.u.{c}"] for c in CHANNELS])
