"""External disturbance of Section 5, per actuation channel (docs/conventions.md, "Disturbance").

Channel order as the actuation: base force x, y, z (N, inertial frame), base torque x, y, z
(N m, body frame), joint torques 1-3 (N m). Each channel is A sin(omega t + phase); the paper's
cosines have phase pi/2. The wrench acting on the robot is ``gain`` times this profile: Eq. 19
writes the disturbance tau_d on the left-hand side, H qdd + C qd + tau_d = tau, so the paper's
model has gain = -1.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

_HALF_PI = np.pi / 2


@dataclass(frozen=True)
class DisturbanceProfile:
    """Amplitudes (N or N m), angular frequencies (rad/s), phases (rad) and gain."""

    amplitude: tuple = (0.1, 0.01, 0.02, 0.4, 0.3, 0.2, 0.1, 0.108, -0.1)
    omega: tuple = (0.3, 0.1, 0.3, 0.3, 0.1, 0.3, 1.2, 0.1, 0.6)
    phase: tuple = (0.0, _HALF_PI, 0.0, 0.0, _HALF_PI, 0.0, 0.0, 0.0, 0.0)
    gain: float = -1.0
    enabled: bool = True
    _arrays: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        arrays = tuple(np.asarray(v, dtype=float) for v in (self.amplitude, self.omega, self.phase))
        object.__setattr__(self, "_arrays", arrays)

    def __call__(self, t: float) -> np.ndarray:
        """Disturbance wrench on the robot at time t (s), 9 channels."""
        amp, omega, phase = self._arrays
        if not self.enabled:
            return np.zeros_like(amp)
        return self.gain * amp * np.sin(omega * t + phase)
