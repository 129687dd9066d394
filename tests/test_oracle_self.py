"""The oracle itself (verification/lagrangian_oracle.py): independent of the code under test,
internally consistent (two formulations of each quantity), and reading what the FMUs declare."""
import ast
import math
from pathlib import Path

import numpy as np
import pytest

from verification import lagrangian_oracle as oracle
from verification import references

ROOT = Path(__file__).resolve().parent.parent


def _states(n, seed, nq=9):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.uniform(-np.pi, np.pi, nq)
        q[4] = rng.uniform(-1.3, 1.3)            # pitch away from the Euler singularity
        yield q, rng.normal(size=nq), rng.normal(size=nq)


def test_oracle_imports_nothing_of_the_code_under_test():
    for name in ("lagrangian_oracle.py", "references.py"):
        tree = ast.parse((ROOT / "verification" / name).read_text())
        imported = {a.name.split(".")[0] for node in ast.walk(tree)
                    if isinstance(node, ast.Import) for a in node.names}
        imported |= {node.module.split(".")[0] for node in ast.walk(tree)
                     if isinstance(node, ast.ImportFrom) and node.module}
        assert not imported & {"spacerobot", "fmus", "cosim", "pinocchio"}, (name, imported)


def test_robot_file_holds_tables_2_and_3():
    # The numbers of the paper's Tables 2 and 3, typed in here, against what the oracle reads.
    r = oracle.load()
    assert [b.mass for b in r.bodies] == [100.0, 8.0, 10.0, 10.0]
    assert [b.diagonal for b in r.bodies] == [(30.0, 30.0, 30.0), (0.2, 0.0064, 0.2),
                                             (0.008, 0.8, 0.8), (0.008, 0.8, 0.8)]
    assert all(b.products == (0.0, 0.0, 0.0) for b in r.bodies)
    assert r.dh == ((math.pi / 2, 0.5, 0.5), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0))
    assert r.mount == (0.0, 0.0, 0.5) and r.total_mass == 128.0


def test_inertia_tensor_puts_each_named_moment_on_its_axis():
    body = oracle.Body(1.0, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3))
    np.testing.assert_array_equal(body.tensor, [[1.0, 0.1, 0.2], [0.1, 2.0, 0.3],
                                                [0.2, 0.3, 3.0]])


def test_parameters_round_trip_and_parametric_change():
    r = oracle.load()
    assert oracle.from_parameters(oracle.to_parameters(r, "model."), "model.") == r
    p = oracle.parametric_change(r)
    assert p.base.mass == 90.0 and p.base.diagonal == (27.0, 27.0, 27.0)
    assert p.links[2].mass == 11.0 and p.links[2].diagonal == (0.0088, 0.88, 0.88)
    assert p.links[:2] == r.links[:2]


def test_dalembert_bias_equals_christoffel_form():
    """C qd two ways inside the oracle: Christoffel symbols of H (dH/dq by 9 complex steps) and
    d'Alembert's sum over bodies (Jdot qd by one complex step). Tolerance 1e-12 relative: both
    exact to rounding (measured ~1e-15)."""
    r = oracle.load()
    for q, qd, _ in _states(20, 1):
        expected = oracle.christoffel_c(r, q, qd) @ qd
        got = oracle.bias(r, q, qd)
        assert np.max(np.abs(got - expected)) <= 1e-12 * np.max(np.abs(expected))


def test_generalized_force_by_virtual_power_and_its_inverse():
    """Q . qd = f . v_base + (R tau_body) . omega_base + tau_m . th_dot, with v_base, omega_base
    from the oracle's base Jacobian; ``actuation`` inverts ``generalized_force``. 1e-12: exact."""
    r = oracle.load()
    for q, qd, u in _states(20, 2):
        force = oracle.generalized_force(r, q, u)
        jv0, jw0 = oracle.jacobians(r, q)[0]
        power = (u[:3] @ (jv0 @ qd) + (oracle.base_rotation(q[3:6]) @ u[3:6]) @ (jw0 @ qd)
                 + u[6:] @ qd[6:])
        assert force @ qd == pytest.approx(power, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(oracle.actuation(r, q, force), u, rtol=0, atol=1e-12)


def test_forward_and_inverse_dynamics_invert_each_other():
    r = oracle.load()
    for q, qd, u in _states(10, 3):
        qdd = oracle.forward_dynamics(r, q, qd, u)
        np.testing.assert_allclose(oracle.inverse_dynamics(r, q, qd, qdd),
                                   oracle.generalized_force(r, q, u), rtol=0, atol=1e-11)


def test_free_flight_conserves_momenta_in_the_oracle_integration():
    """The oracle's own equations (solve_ivp DOP853, 1e-12) conserve p and L about the CoM:
    1e-10 relative over 2 s (measured ~1e-13)."""
    r = oracle.load()
    x0 = np.concatenate((references.PAPER_START, [0.05, -0.03, 0.02, 0.1, 0.02, 0.12, 0.3,
                                                  -0.25, 0.4]))
    times = np.linspace(0.0, 2.0, 5)
    xs = oracle.simulate_held(r, x0, times, np.zeros((len(times), 9)))
    p0, l0, _ = oracle.momenta(r, xs[0, :9], xs[0, 9:])
    for x in xs[1:]:
        p, ang, _ = oracle.momenta(r, x[:9], x[9:])
        assert np.max(np.abs(p - p0)) <= 1e-10 * np.max(np.abs(p0))
        assert np.max(np.abs(ang - l0)) <= 1e-10 * np.max(np.abs(l0))


def test_fuzzy_reference_is_the_identity_then_saturation_for_the_paper_numbers():
    # NOTES: evenly spaced triangles of width = spacing and singletons at the same centres give
    # the identity on [-5, 5], saturated outside. 1e-12: one division of O(1) sums.
    for s in np.linspace(-8, 8, 321):
        assert references.fuzzy(s) == pytest.approx(float(np.clip(s, -5, 5)), abs=1e-12)


def test_quintic_reference_meets_its_boundary_conditions():
    q, qd, qdd = references.quintic(10.0, references.PAPER_START, references.PAPER_END)
    np.testing.assert_allclose(q, (references.PAPER_START + references.PAPER_END) / 2,
                               rtol=0, atol=1e-15)
    for t in (0.0, 20.0):
        q, qd, qdd = references.quintic(t, references.PAPER_START, references.PAPER_END)
        assert not qd.any() and not qdd.any()


@pytest.mark.fmu
def test_oracle_reads_every_robot_parameter_the_fmus_declare(fmu_dir):
    """Every robot parameter of the Plant (and model.* of the Controller) is a name the oracle
    reads: a new robot parameter cannot be ignored by the reference."""
    from fmpy import read_model_description
    read = set(oracle.to_parameters(oracle.load()))
    for model, prefix in (("Plant", ""), ("Controller", "model.")):
        md = read_model_description(str(fmu_dir / f"{model}.fmu"))
        declared = {v.name[len(prefix):] for v in md.modelVariables
                    if v.causality == "parameter" and v.name.startswith(prefix)
                    and v.name.split(".")[len(prefix.split(".")) - 1].startswith(("base", "link"))}
        assert declared == read, (model, declared ^ read)
