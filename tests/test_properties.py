"""Property-based tests of the core (hypothesis): random robots, states and inputs.

Random robot descriptions (1 to 6 links; masses 0.5 .. 200 kg; inertia tensors R diag(I) R^T
with principal moments satisfying the triangle inequality with a 1 % margin and a random
orientation R, so products of inertia are nonzero; random CoMs, mount and DH rows) built as
``spacerobot.robot.RobotDescription`` and, from the same numbers, as the oracle's robot
(verification/lagrangian_oracle.py, which shares no code with the runtime). Properties:

* H(q) of the runtime (pinocchio CRBA) equals the oracle's sum over bodies, and the oracle's
  H (not symmetrised by construction) is symmetric; both positive definite; the system CoM,
  momenta and kinetic energy equal the oracle's;
* free flight (zero actuation) conserves linear and angular momentum (RK4, 1 ms, 0.1 s);
* forward and inverse dynamics invert each other, and forward dynamics equals the oracle's
  H^-1 (Q - C qd);
* the fuzzy map is odd, monotone non-decreasing, bounded by its output range, and equals the
  rule-by-rule Sugeno evaluation of verification/references.py.

Runtime kept small and reproducible for CI: ``derandomize=True`` (the same examples every run),
a fixed number of examples, no deadline (the first call builds a pinocchio model).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spacerobot.dynamics import RobotDynamics, generalized_force
from spacerobot.fuzzy import FuzzyMap
from spacerobot.integrator import integrate, plant_rhs
from spacerobot.robot import DH, Link, RigidBody, RobotDescription
from verification import lagrangian_oracle as oracle
from verification import references

SETTINGS = settings(max_examples=20, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _unit(lo=-1.0, hi=1.0):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _rotation(a, b, c) -> np.ndarray:
    return oracle.rz(a) @ oracle.ry(b) @ oracle.rx(c)


@st.composite
def inertia(draw, mass):
    """(diagonal, products) of R diag(I1, I2, I3) R^T, I3 in [|I1 - I2|, I1 + I2] with 1 %."""
    scale = mass * draw(_unit(0.002, 0.2))                      # kg m^2
    i1, i2 = scale * draw(_unit(0.05, 1.0)), scale * draw(_unit(0.05, 1.0))
    lo, hi = abs(i1 - i2) * 1.01 + 1e-3 * scale, (i1 + i2) * 0.99
    i3 = lo + (hi - lo) * draw(_unit(0.0, 1.0))
    r = _rotation(*(draw(_unit(-math.pi, math.pi)) for _ in range(3)))
    tensor = r @ np.diag([i1, i2, i3]) @ r.T
    return ((tensor[0, 0], tensor[1, 1], tensor[2, 2]), (tensor[0, 1], tensor[0, 2], tensor[1, 2]))


@st.composite
def robots(draw, max_links=6):
    """(RobotDescription, oracle Robot) of the same random numbers."""
    n = draw(st.integers(1, max_links))
    bodies = []
    for i in range(n + 1):
        mass = draw(_unit(20.0, 200.0)) if i == 0 else draw(_unit(0.5, 15.0))
        bodies.append((mass, *draw(inertia(mass))))
    mount = tuple(draw(_unit(-0.6, 0.6)) for _ in range(3))
    coms = [tuple(draw(_unit(-0.7, 0.7)) for _ in range(3)) for _ in range(n)]
    dh = [(draw(_unit(-math.pi, math.pi)), draw(_unit(0.0, 1.5)), draw(_unit(-0.5, 0.5)))
          for _ in range(n)]
    desc = RobotDescription(
        base=RigidBody(bodies[0][0], bodies[0][1], bodies[0][2]), mount=mount,
        links=tuple(Link(RigidBody(m, diag, prod), com, DH(*row))
                    for (m, diag, prod), com, row in zip(bodies[1:], coms, dh)))
    ref = oracle.Robot(base=oracle.Body(*bodies[0]), mount=mount,
                       links=tuple(oracle.Body(m, diag, prod, com)
                                   for (m, diag, prod), com in zip(bodies[1:], coms)),
                       dh=tuple(dh))
    return desc, ref


@st.composite
def states(draw, nq, rate=1.0):
    q = np.array([draw(_unit()) for _ in range(3)]
                 + [draw(_unit(-math.pi, math.pi)), draw(_unit(-1.2, 1.2)),
                    draw(_unit(-math.pi, math.pi))]
                 + [draw(_unit(-math.pi, math.pi)) for _ in range(nq - 6)])
    qd = np.array([draw(_unit(-rate, rate)) for _ in range(nq)])
    return q, qd


def _rel(a, b):
    """max |a - b| / max(1, max |b|): relative, absolute for values below 1 (zero inputs)."""
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


@SETTINGS
@given(st.data())
def test_mass_matrix_is_symmetric_positive_definite_and_matches_the_oracle(data):
    """1e-10 relative (the runtime against the oracle) and 1e-13 (the oracle's symmetry):
    exact formulations, measured <= 1.2e-15 and 2e-16 on these examples."""
    desc, ref = data.draw(robots())
    q, qd = data.draw(states(6 + desc.n_joints))
    dyn = RobotDynamics(desc)
    h = dyn.mass_matrix(q)
    h_ref = oracle.mass_matrix(ref, q)
    assert _rel(h, h_ref) <= 1e-10
    assert np.max(np.abs(h_ref - h_ref.T)) <= 1e-13 * np.max(np.abs(h_ref))
    assert np.linalg.eigvalsh(h)[0] > 0 and np.linalg.eigvalsh(h_ref)[0] > 0
    # the diagnostics the Plant FMU outputs: CoM, momenta, kinetic energy (same 1e-10)
    lin, ang, com = oracle.momenta(ref, q, qd)
    assert _rel(dyn.center_of_mass(q), com) <= 1e-10
    p, l_com = dyn.momentum(q, qd)
    assert _rel(p, lin) <= 1e-10 and _rel(l_com, ang) <= 1e-10
    assert abs(dyn.kinetic_energy(q, qd) - oracle.kinetic_energy(ref, q, qd)) <= 1e-10 * max(
        1.0, oracle.kinetic_energy(ref, q, qd))


@SETTINGS
@given(st.data())
def test_free_flight_conserves_momentum(data):
    """Zero actuation, RK4 at 1 ms over 0.1 s from a random state with rates <= 0.5: linear
    momentum and angular momentum about the system CoM stay constant to 1e-9 of their size
    (plus 1e-12 absolute for a robot drawn at rest); measured drifts <= 4e-16 (p) and 3.4e-15
    (L): rounding, RK4's truncation is below it at these rates. A non-conservative term in the
    dynamics (a wrong Coriolis entry) drifts by >= 1e-6."""
    desc, _ = data.draw(robots())
    dyn = RobotDynamics(desc)
    q, qd = data.draw(states(dyn.nq, rate=0.5))
    x = np.concatenate((q, qd))
    p0, l0 = dyn.momentum(q, qd)
    x = integrate(plant_rhs, 0.0, x, np.zeros(dyn.nq), 0.1, 1e-3, dyn)
    p, ang = dyn.momentum(x[:dyn.nq], x[dyn.nq:])
    assert np.max(np.abs(p - p0)) <= 1e-9 * np.max(np.abs(p0)) + 1e-12
    assert np.max(np.abs(ang - l0)) <= 1e-9 * np.max(np.abs(l0)) + 1e-12


@SETTINGS
@given(st.data())
def test_forward_and_inverse_dynamics_invert_each_other_and_match_the_oracle(data):
    """inverse(forward(Q)) = Q and forward = oracle H^-1 (Q - C qd), both to 1e-14 cond(H)
    relative (rounding amplified by the conditioning of H; measured <= 4.1e-17 cond(H))."""
    desc, ref = data.draw(robots())
    dyn = RobotDynamics(desc)
    q, qd = data.draw(states(dyn.nq))
    u = np.array([data.draw(_unit(-10.0, 10.0)) for _ in range(dyn.nq)])
    force = generalized_force(q, u)
    qdd = dyn.forward_dynamics(q, qd, force)
    tol = 1e-14 * np.linalg.cond(dyn.mass_matrix(q))
    assert _rel(dyn.inverse_dynamics(q, qd, qdd), force) <= tol
    assert _rel(qdd, oracle.forward_dynamics(ref, q, qd, u)) <= tol


@settings(max_examples=40, deadline=None, derandomize=True)
@given(input_range=_unit(0.5, 10.0), width_factor=_unit(0.51, 3.0),
       output_range=_unit(0.1, 10.0), s=st.lists(_unit(-20.0, 20.0), min_size=2, max_size=30))
def test_fuzzy_map_is_odd_monotone_bounded_and_the_sugeno_rules(input_range, width_factor,
                                                                output_range, s):
    spacing = 2 * input_range / 6
    f = FuzzyMap(input_range=input_range, width=width_factor * spacing,
                 output_range=output_range)
    s = np.sort(np.array(s))
    out = f(s)
    # 1e-12 of the output range: sums of a few products of O(1) numbers
    tol = 1e-12 * output_range
    assert np.all(np.diff(out) >= -tol)
    assert np.all(np.abs(out) <= output_range + tol)
    np.testing.assert_allclose(f(-s), -out, rtol=0, atol=tol)
    expected = [references.fuzzy(v, input_range, f.width, output_range) for v in s]
    np.testing.assert_allclose(out, expected, rtol=0, atol=tol)


@pytest.mark.parametrize("n_links", [1, 6])
def test_the_strategy_reaches_both_ends_of_the_link_count(n_links):
    # The properties above hold for any n; make sure the strategy does produce 1 and 6 links.
    found = []

    @settings(max_examples=60, deadline=None, derandomize=True)
    @given(robots())
    def collect(pair):
        found.append(pair[0].n_joints)

    collect()
    assert n_links in found
