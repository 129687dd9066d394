"""The performance measures of study.measures against cases with known answers."""
from __future__ import annotations

import numpy as np
import pytest

from study import measures


@pytest.mark.parametrize("horizon", [1.0, 5.0, 30.0])
def test_itae_of_exponential_matches_closed_form(horizon):
    # e = exp(-t): int_0^T t e^-t dt = 1 - (1 + T) e^-T
    t = np.linspace(0.0, horizon, int(round(horizon / 1e-3)) + 1)
    got = measures.itae(t, np.exp(-t))
    exact = 1.0 - (1.0 + horizon) * np.exp(-horizon)
    assert got == pytest.approx(exact, rel=1e-6)


def test_itae_uses_absolute_value_and_columns():
    t = np.linspace(0.0, 5.0, 5001)
    e = np.column_stack([np.exp(-t), -np.exp(-t), -3.0 * np.exp(-t)])
    got = measures.itae(t, e)
    exact = 1.0 - 6.0 * np.exp(-5.0)
    assert got == pytest.approx([exact, exact, 3 * exact], rel=1e-6)


def test_itae_horizon_truncates_the_same_samples():
    t = np.linspace(0.0, 30.0, 30001)
    e = np.exp(-t)
    assert measures.itae(t, e, horizon=20.0) == pytest.approx(1.0 - 21.0 * np.exp(-20.0),
                                                             rel=1e-6)


def test_itae_of_constant_error_is_half_t_squared():
    t = np.linspace(0.0, 4.0, 41)
    assert measures.itae(t, np.full(41, 0.5)) == pytest.approx(0.5 * 16.0 / 2.0, rel=1e-12)


def test_itae_rejects_mismatched_lengths():
    with pytest.raises(ValueError):
        measures.itae(np.arange(3.0), np.zeros(4))


def test_chattering_measures_separate_sign_switching_from_smooth():
    h = 1e-3
    t = np.arange(0.0, 10.0 + h / 2, h)
    smooth = np.sin(2 * np.pi * 0.5 * t)               # 0.5 Hz, amplitude 1
    chatter = np.where(np.arange(len(t)) % 2, 1.0, -1.0)  # flips every step
    tv = measures.total_variation_rate(t, np.column_stack([smooth, chatter]))
    assert tv[0] == pytest.approx(4 * 1.0 * 0.5, rel=1e-2)
    assert tv[1] == pytest.approx(2.0 / h, rel=1e-3)
    hf = measures.high_frequency_share(t, np.column_stack([smooth, chatter]), cutoff=10.0)
    assert hf[0] < 1e-4 and hf[1] > 0.999


def test_steady_state_peak_uses_the_last_window_only():
    t = np.linspace(0.0, 30.0, 3001)
    u = np.where(t < 20.0 - 1e-9, 100.0, 0.25)
    assert measures.steady_state_peak(t, u[:, None], last=10.0)[0] == pytest.approx(0.25)
