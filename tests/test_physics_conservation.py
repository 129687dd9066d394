"""Conservation laws, power balance and integrator order of the plant (verification/validate.py)."""
import numpy as np
import pytest

from verification import validate as v


@pytest.fixture(scope="module")
def free_flight(tmp_path_factory):
    from fmus import build as build_fmus
    path = build_fmus.build_fmu("Plant", tmp_path_factory.mktemp("plant_fmu"))
    return {c.name: c for c in v.check_free_flight(v.run_free_flight_fmu(path))}


@pytest.mark.fmu
def test_free_flight_momentum_and_energy_conserved(free_flight):
    """Plant FMU, zero inputs, 20 s from Q_START with nonzero rates on all 9 coordinates
    (joints turn by 1-3 rad), default settings (1 ms communication step, max_step 1 ms):
    linear momentum, angular momentum about the system CoM and kinetic energy stay constant.

    Tolerance 1e-9 relative drift (max over the run / initial max-norm): RK4's global error at
    h = 1 ms is ~C h^4 ~ 1e-12 for this motion (the order test measures 5e-9 at 5 ms on a 4x
    faster motion); measured drifts are 1e-14 .. 1e-13, so 1e-9 has margin and would still
    catch a dynamics error (any non-conservative term shows at 1e-6 or more).
    """
    for name in ("free flight: linear momentum drift",
                 "free flight: angular momentum (about CoM) drift",
                 "free flight: kinetic energy drift"):
        assert free_flight[name].measured <= 1e-9, free_flight[name]


@pytest.mark.fmu
def test_free_flight_com_moves_uniformly_on_a_line(free_flight):
    """The system CoM (the oracle's, from the output q) follows
    com(0) + p(0) t / m_tot. Tolerance 1e-9 of the distance travelled |v| t_end, as above."""
    c = free_flight["free flight: CoM off straight uniform line"]
    assert c.measured <= 1e-9, c


@pytest.mark.fmu
def test_plant_fmu_diagnostics_match_oracle(free_flight):
    """The FMU's momentum, angular_momentum and kinetic_energy outputs equal the oracle's sums
    over bodies (m v, I w + m (r - com) x v, qd^T H qd / 2) at t = 0 and t = 20 s. Tolerance
    1e-10 relative: exact formulas on the same state."""
    c = free_flight["FMU p, L, T outputs vs oracle"]
    assert c.measured <= 1e-10, c


def test_power_balance_under_actuation():
    """Smooth sinusoidal actuation on all 9 channels, held per 10 ms step as in the plant FMU,
    5 s, RK4 max_step 1 ms: T(t) - T(0) equals the work W = int qd . Q(q, u) dt, W integrated
    with the same RK4 stages as the state.

    Tolerance 1e-9 of max |W|: the residual is RK4's error ~ C h^4 (measured 8e-15 at 1 ms,
    rounding level). That it *is* the integrator's error is shown at coarse steps
    (25 ms and 12.5 ms, 50 ms hold, residuals ~1e-9 and ~1e-10): halving h divides it by
    16 +- 3 (RK4's order 4; measured 16.6).
    """
    checks = {c.name: c for c in v.check_power_balance()}
    c = checks["power balance: dT = int qd.Q dt (h = 1 ms)"]
    assert c.measured <= 1e-9, c
    ratio = checks["power balance residual ratio h = 25 / 12.5 ms"]
    assert 13 <= ratio.measured <= 19, ratio


def test_rk4_fourth_order_convergence():
    """integrate() with max_step 20, 10, 5 ms over 2 s (actuated, fast free-flying motion)
    against scipy DOP853 at rtol = atol = 1e-13: each halving divides the final-state error
    by 16 +- 3 (2^4 for RK4; the band allows the h^5 term still visible at 20 ms; measured
    14.9 and 15.5). The errors (1e-6 .. 5e-9) stay > 1e3 times the reference's error."""
    errs = v.convergence_errors((0.02, 0.01, 0.005))
    assert errs[-1] > 1e-10  # far above DOP853's ~1e-12
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios >= 13) & (ratios <= 19)), ratios
