"""The numbers of the paper the study compares against (Section 5, Fig. 8, Table 4).

Source: Shibabw & Tamiru, Table 4 ("ITAE for a FFSRMS with FSMC"), columns in paper order
x, y, z (m) and phi, theta, psi, th1, th2, th3 (rad, as the table's header says); the horizon
of the integral is not stated. Steady-state bounds: the text under Fig. 8.
"""
from __future__ import annotations

import numpy as np

#: Row names of the study, in the order of Table 4.
PAPER_VARIANTS = ("fsmc-nominal", "smc-nominal", "fsmc-disturbance", "smc-disturbance",
         "fsmc-parametric", "smc-parametric")
COLUMNS = ("x", "y", "z", "phi", "theta", "psi", "th1", "th2", "th3")
CONDITIONS = ("nominal", "disturbance", "parametric")

#: Table 4, ITAE = int t |e_i(t)| dt, one row per case (m s^2 for x, y, z; rad s^2 otherwise).
TABLE4 = {
    "fsmc-nominal": (5.052e-2, 1.516e-1, 1.010e-1, 5.752e-2, 4.174e-2, 2.822e-2,
                     4.409e-2, 1.763e-1, 8.817e-2),
    "smc-nominal": (6.933e-2, 2.284e-1, 1.482e-1, 7.825e-2, 5.425e-2, 1.586e-2,
                    5.951e-2, 2.680e-1, 1.229e-1),
    "fsmc-disturbance": (5.568e-2, 1.553e-1, 1.080e-1, 1.005e-1, 1.055e-1, 2.224e-2,
                         1.745e-1, 5.247e-1, 9.796e-1),
    "smc-disturbance": (6.935e-2, 2.284e-1, 1.482e-1, 8.314e-2, 8.443e-2, 1.570e-2,
                        1.820e-1, 7.333e-1, 1.453e0),
    "fsmc-parametric": (5.607e-2, 1.676e-1, 1.109e-1, 6.019e-2, 4.459e-2, 2.659e-2,
                        9.721e-2, 2.232e-1, 1.650e-2),
    "smc-parametric": (6.627e-2, 2.164e-1, 1.402e-1, 7.520e-2, 5.138e-2, 1.525e-2,
                       5.607e-2, 2.464e-1, 1.337e-1),
}


def table4(case: str) -> np.ndarray:
    """Table 4 row of ``case`` as an array in paper order."""
    return np.array(TABLE4[case], dtype=float)


#: Steady-state bounds stated under Fig. 8: (channel group, channels, bound, unit).
STEADY_STATE_BOUNDS = (
    ("joint torques", ("tau1", "tau2", "tau3"), 0.5, "N m"),
    ("base torques", ("torque_x", "torque_y", "torque_z"), 2.0, "N m"),
    ("base thrust", ("force_x", "force_y", "force_z"), 1.0, "N"),
)


#: Not in the paper: our guess at the round initial deviation behind the FSMC-nominal row of
#: Table 4 (m for x, y, z; rad for the joints): 25, 75, 50 mm and 1.25, 5, 2.5 degrees. The
#: report compares the ratios of the fitted deviation with these (``GUESSED_GROUPS``) and the K
#: they would imply (Table 4 / guess) with ours. The attitude columns have no round guess.
GUESSED_DEVIATION = {"x": 0.025, "y": 0.075, "z": 0.050,
                     "th1": np.deg2rad(1.25), "th2": np.deg2rad(5.0), "th3": np.deg2rad(2.5)}
GUESSED_GROUPS = (("x", "y", "z"), ("th1", "th2", "th3"))
