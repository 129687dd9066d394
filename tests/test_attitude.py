"""The written-out torque maps equal their matrix definitions with E of Eq. 2 (corrected)."""
import numpy as np

from spacerobot.attitude import (body_rate_matrix, body_torque_from_generalized,
                                 generalized_from_body_torque)
from spacerobot.dynamics import actuation, generalized_force


def test_torque_maps_match_the_body_rate_matrix():
    rng = np.random.default_rng(3)
    for _ in range(200):
        euler = rng.uniform(-1.4, 1.4, 3)
        tau = rng.normal(size=3)
        e = body_rate_matrix(euler)
        # 1e-13: a handful of O(1) products; the solve of a well-conditioned 3x3 (|theta| < 1.4)
        np.testing.assert_allclose(generalized_from_body_torque(euler, tau), e.T @ tau,
                                   rtol=0, atol=1e-13)
        np.testing.assert_allclose(body_torque_from_generalized(euler, tau),
                                   np.linalg.solve(e.T, tau), rtol=1e-12, atol=1e-12)


def test_actuation_inverts_generalized_force():
    rng = np.random.default_rng(4)
    q, u = rng.uniform(-1, 1, 9), rng.normal(size=9)
    np.testing.assert_allclose(actuation(q, generalized_force(q, u)), u, rtol=1e-13, atol=1e-14)
