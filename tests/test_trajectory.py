"""Quintic trajectory: boundary conditions, agreement with the coefficient form, hold."""
import numpy as np
import pytest

from spacerobot.config import Q_END, Q_START
from spacerobot.trajectory import quintic, quintic_coefficients

T0, TF = 0.0, 20.0


def test_boundary_conditions():
    for t, expected in ((T0, Q_START), (TF, Q_END)):
        q, qd, qdd = quintic(t, Q_START, Q_END, T0, TF)
        np.testing.assert_allclose(q, expected, atol=1e-15)
        assert np.all(qd == 0) and np.all(qdd == 0)


def test_matches_coefficient_form_of_section_3_3():
    # The paper's 6x6 system: a0..a5 from boundary conditions. 1e-12: the two forms are
    # algebraically equal; the coefficient solve loses a few digits to conditioning at t^5.
    a = quintic_coefficients(Q_START, Q_END, T0, TF)
    for t in np.linspace(T0, TF, 41):
        powers = t ** np.arange(6)
        q, qd, qdd = quintic(t, Q_START, Q_END, T0, TF)
        np.testing.assert_allclose(q, powers @ a, atol=1e-12)
        dpow = np.array([0, 1, 2 * t, 3 * t**2, 4 * t**3, 5 * t**4])
        np.testing.assert_allclose(qd, dpow @ a, atol=1e-12)
        ddpow = np.array([0, 0, 2, 6 * t, 12 * t**2, 20 * t**3])
        np.testing.assert_allclose(qdd, ddpow @ a, atol=1e-12)


def test_velocity_is_derivative_of_position():
    # Central difference with h = 1e-5 s: truncation ~ h^2 q''' ~ 1e-12, rounding ~ 1e-11.
    h = 1e-5
    for t in (0.3, 7.0, 13.1, 19.9):
        q_plus = quintic(t + h, Q_START, Q_END, T0, TF)
        q_minus = quintic(t - h, Q_START, Q_END, T0, TF)
        _, qd, qdd = quintic(t, Q_START, Q_END, T0, TF)
        np.testing.assert_allclose((q_plus[0] - q_minus[0]) / (2 * h), qd, atol=1e-9)
        np.testing.assert_allclose((q_plus[1] - q_minus[1]) / (2 * h), qdd, atol=1e-9)


@pytest.mark.parametrize("t", [-1.0, 20.0 + 1e-9, 25.0, 1e6])
def test_holds_outside_the_manoeuvre(t):
    q, qd, qdd = quintic(t, Q_START, Q_END, T0, TF)
    np.testing.assert_array_equal(q, Q_START if t < T0 else Q_END)
    assert not qd.any() and not qdd.any()
