"""External disturbance of Section 5, per actuation channel (docs/conventions.md, "Disturbance").

Channel order as the actuation: base force x, y, z (N, inertial frame), base torque x, y, z
(N m, body frame), joint torques 1..n (N m). Each channel is A sin(omega t + phase); the paper's
cosines have phase pi/2. The wrench acting on the robot is ``gain`` times this profile: Eq. 19
writes the disturbance tau_d on the left-hand side, H qdd + C qd + tau_d = tau, so the paper's
model has gain = -1.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

@dataclass(frozen=True)
class DisturbanceProfile:
    """Amplitudes (N or N m), angular frequencies (rad/s), phases (rad), one per channel, and
    gain. The paper's values are the ``[task.disturbance]`` of data/robot.toml
    (``spacerobot.config.DisturbanceConfig`` reads them)."""

    amplitude: tuple
    omega: tuple
    phase: tuple
    gain: float = -1.0
    enabled: bool = True
    _arrays: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        arrays = tuple(np.asarray(v, dtype=float) for v in (self.amplitude, self.omega, self.phase))
        object.__setattr__(self, "_arrays", arrays)

    def __call__(self, t: float) -> np.ndarray:
        """Disturbance wrench on the robot at time t (s), one value per channel."""
        amp, omega, phase = self._arrays
        if not self.enabled:
            return np.zeros_like(amp)
        return self.gain * amp * np.sin(omega * t + phase)
