"""Kinematics and actuation mapping against independent references (verification/validate.py)."""
import pytest

from verification import validate as v


@pytest.fixture(scope="module")
def kin():
    return {c.name: c for c in v.check_kinematics(n=100)}


def test_pinocchio_frames_match_dh_chain(kin):
    """Every pinocchio pose (base body, joint frames 1..3, DH frames 1..3 = link frames, link
    CoMs, end-effector frame) equals the oracle's DH chain of Eq. 3 / Table 3 on 100 random q.

    Tolerance 1e-12 m (max abs entry of the 4x4 poses): a pose is a product of at most ~10
    rotations with translations of ~3 m, so rounding is ~1e-15 m (measured 4e-16 m).
    """
    c = kin["pinocchio frames (base, joints, DH 1..3, CoMs, EE) vs DH chain"]
    assert c.measured <= 1e-12, c


def test_project_dh_chain_and_end_effector(kin):
    """spacerobot.kinematics (frames, CoMs) and both end_effector_position functions agree
    with the oracle's chain. Tolerance 1e-12 m, same reasoning as above."""
    assert kin["spacerobot.kinematics vs oracle DH chain"].measured <= 1e-12
    assert kin["end-effector position (dynamics, kinematics)"].measured <= 1e-12


def test_eq3_closed_form_and_attitude(kin):
    """The printed closed form of Eq. 3 is the product Rz Tz Tx Rx, and
    attitude.rotation_matrix is Rz(psi) Ry(theta) Rx(phi). Tolerance 1e-12 (rounding only)."""
    assert kin["Eq. 3 closed form = Rz Tz Tx Rx product"].measured <= 1e-12
    assert kin["attitude.rotation_matrix = Rz(psi) Ry(theta) Rx(phi)"].measured <= 1e-12


def test_body_rate_matrix_matches_rotation_derivative(kin):
    """attitude.body_rate_matrix(euler) @ euler_rate equals vee(R^T dR/dt), dR/dt by complex
    step (h = 1e-30) along eta + t eta_dot, on 100 random attitudes and rates.

    Tolerance 1e-12 relative: the complex step is exact to rounding (measured 4e-16); a sign
    or factor misprint of the kind Eq. 2 has would give O(1) errors.
    """
    c = kin["body_rate_matrix vs vee(R^T dR/dt) (complex step)"]
    assert c.measured <= 1e-12, c


def test_generalized_force_of_base_wrench():
    """Q = generalized_force(q, u) equals (a) -rnea(q, 0, 0, fext) with the base force and body
    torque as an external wrench on the base body in pinocchio, and (b) virtual power
    Q . qd = f . v_CoM + tau_body . omega_body + tau_m . th_dot for random qd.

    Tolerance 1e-10 relative: both are exact identities (measured ~4e-16); a missing E^T, or
    E instead of E^T, gives O(1) errors.
    """
    checks = {c.name: c for c in v.check_generalized_force(n=100)}
    assert checks["Q[0:6] vs pinocchio rnea with base wrench"].measured <= 1e-10
    assert checks["virtual power Q.qd = f.v + tau.omega_b + tau_m.thd"].measured <= 1e-10


def test_model_order_gives_pinocchio_its_configuration():
    """RobotDynamics.model_order (public; the viewer maps recorded runs with it): pinocchio's
    model at q[model_order] puts the base body at base_transform(q) (paper order, yaw-pitch-roll
    of Eq. 1) and joint i at th_i; the map is its own inverse and a copy. Tolerance 1e-12 (4x4
    products of metre-sized numbers, rounding only)."""
    import numpy as np
    import pinocchio as pin

    from spacerobot import kinematics, robot
    from spacerobot.dynamics import RobotDynamics

    dyn = RobotDynamics(robot.nominal())
    order = dyn.model_order
    assert order.tolist() == [0, 1, 2, 5, 4, 3, 6, 7, 8]
    np.testing.assert_array_equal(order[order], np.arange(dyn.nq))
    order[0] = 1
    assert dyn.model_order[0] == 0
    q = np.array([0.3, -0.2, 0.1, 0.4, -0.3, 1.1, 0.5, -0.7, 0.2])
    pin.forwardKinematics(dyn.model, dyn.data, q[dyn.model_order])
    base = dyn.model.getJointId("base_roll")
    np.testing.assert_allclose(dyn.data.oMi[base].homogeneous, kinematics.base_transform(q),
                               atol=1e-12)
    for i in (1, 2, 3):
        assert q[dyn.model_order][dyn.model.idx_qs[dyn.model.getJointId(f"joint{i}")]] == q[5 + i]
