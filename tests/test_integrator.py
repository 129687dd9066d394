"""The plant's internal integrator over the paper's 20 s run, against a tight reference."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from spacerobot.variants import closed_loop
from spacerobot import robot
from spacerobot.dynamics import RobotDynamics
from spacerobot.integrator import SimulationError, check_state, plant_rhs, substeps
from spacerobot.simulation import simulate


@pytest.mark.slow
def test_default_rk4_is_within_1e12_rad_of_dop853_over_the_20s_run():
    # The closed loop FSMC nominal run at the default settings (1 ms communication step, RK4
    # with max_step = 1 ms) records the plant's held inputs; the same plant is then integrated
    # through the same held inputs by DOP853 at rtol = atol = 1e-13. Measured: 2.5e-14 rad
    # (RK4's local error h^5 q^(5) ~ 1e-15 per step with this slow motion, plus DOP853's own).
    # Asserted < 1e-12 rad: 40x the measured value, room for another libm or pinocchio build,
    # while a wrong RK4 weight (first order) gives ~1e-6 rad.
    run = simulate(closed_loop("fsmc-nominal"), stop=20.0)
    dyn = RobotDynamics(robot.nominal())
    x = np.concatenate((run["q"][0], run["qd"][0]))
    h, worst = 1e-3, 0.0
    for n in range(len(run["time"]) - 1):
        u = run["u"][n] + run["d"][n]
        sol = solve_ivp(plant_rhs, (n * h, (n + 1) * h), x, method="DOP853", rtol=1e-13,
                        atol=1e-13, args=(u, dyn))
        x = sol.y[:, -1]
        worst = max(worst, np.abs(x[:9] - run["q"][n + 1]).max())
    assert worst < 1e-12
    print(f"max |q_rk4 - q_dop853| over 20 s = {worst:.2e}")


def test_substeps_cover_the_step():
    assert substeps(1e-3, 1e-3) == 1
    assert substeps(1e-3, 4e-4) == 3
    assert substeps(1e-2, 1e-3) == 10


def test_state_checks_name_the_problem():
    x = np.zeros(18)
    x[4] = np.pi / 2
    with pytest.raises(SimulationError, match="Euler-angle singularity"):
        check_state(x, 1.0)
    x[4], x[11] = 0.0, np.nan
    with pytest.raises(SimulationError, match=r"state x\[11\] = nan is not finite at t = 2"):
        check_state(x, 2.0)
