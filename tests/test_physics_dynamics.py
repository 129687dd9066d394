"""Plant dynamics against the paper's own Lagrangian formulation (verification/lagrangian_oracle.py).

The oracle (Eq. 8-13 in plain numpy, C by Christoffel symbols of H with dH/dq by complex step)
imports nothing from spacerobot: it reads spacerobot/data/robot.toml itself and assembles the
inertia tensors, frames and H on its own (a swapped Ixx/Iyy in the project's assembly shows). Measurements: verification/validate.py, which
prints the same numbers as a table (docs/validation.md).
"""
import numpy as np
import pytest

from verification import validate as v
from spacerobot import robot


def _by_name(checks):
    return {c.name: c for c in checks}


@pytest.fixture(scope="module")
def lagrangian_checks():
    return _by_name(v.check_lagrangian(n=100))


def test_mass_matrix_matches_lagrangian_oracle(lagrangian_checks):
    """H(q) from pinocchio's CRBA equals sum_i J_i^T M_i J_i of the oracle on 100 random q.

    Tolerance 1e-10 relative (max-norm over all entries / max |H|): both are exact
    formulations, so they may only differ by rounding (~1e-15 measured); 1e-10 leaves five
    orders of margin yet catches any modelling slip (a wrong CoM, axis or inertia frame gives
    errors of order 1e-3 .. 1).
    """
    c = lagrangian_checks["H(q) pinocchio vs Lagrangian oracle"]
    assert c.measured <= 1e-10, c


def test_paper_block_formulas_agree(lagrangian_checks):
    """The block formulas of Eq. 11 (H_v, H_vw, H_vm, H_w, H_wm, H_m, with the H_wm and H_bm
    misprints corrected) give the same H after the Euler-rate map. Tolerance 1e-10: exact."""
    c = lagrangian_checks["H oracle vs paper block formulas Eq. 11"]
    assert c.measured <= 1e-10, c


def test_coriolis_matches_christoffel(lagrangian_checks):
    """pinocchio's nonLinearEffects equals C(q, qd) qd with C from the Christoffel symbols of
    the oracle's H on 100 random (q, qd).

    Tolerance 1e-10 relative (max-norm, per sample): dH/dq by complex step (h = 1e-30) has no
    subtractive cancellation, so C is exact to rounding (~1e-14 measured, the einsum sums of
    9x9x9 products lose a digit more than H).
    """
    c = lagrangian_checks["C(q,qd) qd pinocchio vs Christoffel (complex step)"]
    assert c.measured <= 1e-10, c


def test_mass_matrix_positive_definite(lagrangian_checks):
    """H is positive definite on every sample: min eigenvalue / max eigenvalue > 1e-12 (measured
    about 2e-3; the smallest eigenvalue is set by link 1's 0.0064 kg m^2). (Its symmetry is not
    asserted here: the runtime copies CRBA's upper triangle, so it cannot fail; the lower
    triangle is checked entry by entry against the oracle's above.)"""
    c = lagrangian_checks["H positive definite: min eig / max eig"]
    assert c.passed and c.measured > 1e-12, c


def test_hdot_minus_2c_skew_symmetric(lagrangian_checks):
    """N = dH/dt - 2C is skew-symmetric for the Christoffel C (passivity property).

    Tolerance 1e-10 relative to max |N|: the identity holds exactly term by term, so only
    rounding remains (~1e-16 measured).
    """
    c = lagrangian_checks["dH/dt - 2C skew-symmetric"]
    assert c.measured <= 1e-10, c


def test_mass_matrix_matches_oracle_for_parametric_change():
    """Same agreement for the paper's parametric-change plant (other masses and inertias), the
    oracle applying Section 5's changes to robot.toml itself: guards against a formulation that
    is right only for the nominal numbers. Tolerance 1e-10 as above."""
    from verification import lagrangian_oracle as oracle
    checks = _by_name(v.check_lagrangian(desc=robot.parametric_change(), n=20,
                                         ref=oracle.parametric_change(oracle.load())))
    assert checks["H(q) pinocchio vs Lagrangian oracle"].measured <= 1e-10
    assert checks["C(q,qd) qd pinocchio vs Christoffel (complex step)"].measured <= 1e-10


def test_oracle_detects_a_wrong_model():
    """Sanity of the oracle itself: moving link 3's CoM by 1 cm in the plant (not in the oracle)
    must be detected far above the 1e-10 tolerance."""
    from spacerobot.dynamics import RobotDynamics
    import dataclasses
    from verification import lagrangian_oracle as oracle

    desc = robot.nominal()
    links = list(desc.links)
    links[2] = dataclasses.replace(links[2], com=(-0.49, 0.0, 0.0))
    wrong = RobotDynamics(dataclasses.replace(desc, links=tuple(links)))
    q, _ = next(v.random_states(1))
    h_ref = oracle.mass_matrix(oracle.load(), q)
    err = np.max(np.abs(wrong.mass_matrix(q) - h_ref)) / np.max(np.abs(h_ref))
    assert err > 1e-5


def test_forward_inverse_round_trip():
    """qdd = forward_dynamics(q, qd, Q) fed to inverse_dynamics gives Q back, 100 random
    (q, qd, Q); and ABA's qdd equals the oracle's H^-1 (Q - C qd).

    Tolerance 1e-10 relative (max-norm / max |Q|, resp. / max |qdd|) for both: ABA, RNEA and
    the oracle's LU solve are exact algorithms whose rounding is amplified by at most
    cond(H) <= 4.1e2 on these samples, i.e. ~1e-13 (measured ~1e-14).
    """
    checks = _by_name(v.check_round_trip(n=100))
    trip = checks["inverse_dynamics(forward_dynamics(Q)) = Q"]
    solve = checks["forward_dynamics vs oracle H^-1 (Q - C qd)"]
    assert trip.measured <= 1e-10, trip
    assert solve.measured <= 1e-10, solve
