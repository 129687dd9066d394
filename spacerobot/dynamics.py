"""Rigid-body dynamics of the free-flying robot in the paper's coordinates, zero gravity.

    H(q) qdd + C(q, qd) qd = Q,      q = [x, y, z, phi, theta, psi, th1, ..., thn]

The engine is pinocchio: the base is a chain of six 1-DOF joints (translations along the
inertial x, y, z, then rotations about z, y, x) so that pinocchio's coordinates *are* the
position of the base CoM and the yaw-pitch-roll angles of Eq. 1, only in chain order
(x, y, z, psi, theta, phi). The arm is n revolute joints placed by the DH table.
Frames, CoM positions and the actuation channels: docs/conventions.md.

Q is the generalized force. The physical actuation ``u`` (6 + n channels) is
[base force (N, inertial frame), base torque about the base CoM (N m, base body frame),
joint torques (N m)], and Q = [f, E^T tau_body, tau_m] (see ``generalized_force``).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .attitude import body_torque_from_generalized, generalized_from_body_torque
from .robot import RobotDescription

N_BASE = 6


def _chain_permutation(n_joints: int) -> np.ndarray:
    """Index map between paper order (phi, theta, psi) and chain order (psi, theta, phi).

    It is its own inverse: ``paper[perm]`` is chain order and ``chain[perm]`` paper order.
    """
    return np.array([0, 1, 2, 5, 4, 3] + list(range(N_BASE, N_BASE + n_joints)))


def _dh_placement(dh) -> pin.SE3:
    """Constant part Tz(d) Tx(l) Rx(alpha) of a DH transform, as an SE3."""
    ca, sa = np.cos(dh.alpha), np.sin(dh.alpha)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    return pin.SE3(rot, np.array([dh.l, 0.0, dh.d]))


def build_model(desc: RobotDescription) -> tuple[pin.Model, list[int]]:
    """Build the pinocchio model of ``desc``; return it and the end-effector frame ids, one per
    arm in ``desc.chains()`` order."""
    model = pin.Model()
    model.gravity = pin.Motion.Zero()
    parent = 0
    base_chain = [("base_x", pin.JointModelPX()), ("base_y", pin.JointModelPY()),
                  ("base_z", pin.JointModelPZ()), ("base_yaw", pin.JointModelRZ()),
                  ("base_pitch", pin.JointModelRY()), ("base_roll", pin.JointModelRX())]
    for name, joint in base_chain:
        parent = model.addJoint(parent, joint, pin.SE3.Identity(), name)
    model.appendBodyToJoint(parent, pin.Inertia(desc.base.mass, np.zeros(3),
                                                desc.base.inertia_matrix()), pin.SE3.Identity())
    frames = []
    for arm, links, first in desc.arm_links():
        mount = pin.SE3(np.array(arm.rotation, dtype=float), np.asarray(arm.mount, dtype=float))
        add = _add_urdf_arm if arm.urdf is not None else _add_dh_arm
        frames.append(add(model, parent, mount, arm, links, first))
    return model, frames


def _frame_name(arm, name: str) -> str:
    """A joint or frame name of ``arm`` in the model: prefixed by the arm's name, if any."""
    return f"{arm.name}.{name}" if arm.name else name


def _add_dh_arm(model: pin.Model, base_joint: int, mount: pin.SE3, arm, links, first: int) -> int:
    """Add an arm of DH rows (revolute joints about z of each DH frame); return its
    end-effector frame id (the origin of the last DH frame)."""
    parent, placement = base_joint, mount
    for i, link in enumerate(links, start=first + 1):
        parent = model.addJoint(parent, pin.JointModelRZ(), placement,
                                _frame_name(arm, f"joint{i - first}"))
        to_dh_frame = _dh_placement(link.dh)
        inertia_dh = pin.Inertia(link.body.mass, np.asarray(link.com, dtype=float),
                                 link.body.inertia_matrix())
        model.appendBodyToJoint(parent, to_dh_frame.act(inertia_dh), pin.SE3.Identity())
        placement = to_dh_frame
    return model.addFrame(pin.Frame(_frame_name(arm, "end_effector"), parent, placement,
                                    pin.FrameType.OP_FRAME))


def _add_urdf_arm(model: pin.Model, base_joint: int, mount: pin.SE3, arm, links, first: int) -> int:
    """Add the joints of a URDF arm (spacerobot.urdf) after the base: placements and axes from
    the file, each body's mass properties from ``links`` (the FMU parameters); return the
    end-effector frame id."""
    from .urdf import joint_model

    ids = []
    for joint, link in zip(arm.urdf.joints, links):
        parent = base_joint if joint.parent < 0 else ids[joint.parent]
        placement = pin.SE3(np.array(joint.placement))
        if joint.parent < 0:
            placement = mount * placement
        jid = model.addJoint(parent, joint_model(joint), placement, _frame_name(arm, joint.name))
        model.appendBodyToJoint(jid, pin.Inertia(link.body.mass, np.asarray(link.com, dtype=float),
                                                 link.body.inertia_matrix()), pin.SE3.Identity())
        ids.append(jid)
    urdf = arm.urdf
    parent = base_joint if urdf.ee_joint < 0 else ids[urdf.ee_joint]
    placement = pin.SE3(np.array(urdf.ee_placement))
    if urdf.ee_joint < 0:
        placement = mount * placement
    return model.addFrame(pin.Frame(_frame_name(arm, "end_effector"), parent, placement,
                                    pin.FrameType.OP_FRAME))


def generalized_force(q, u) -> np.ndarray:
    """Generalized force Q (paper order) of the physical actuation u (see module docstring)."""
    out = np.array(u, dtype=float)
    out[3:6] = generalized_from_body_torque(q[3:5], out[3:6])
    return out


def actuation(q, generalized) -> np.ndarray:
    """Physical actuation u whose generalized force is ``generalized`` (inverse of the above)."""
    out = np.array(generalized, dtype=float)
    out[3:6] = body_torque_from_generalized(q[3:5], out[3:6])
    return out


def _limits(desc: RobotDescription) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper position limits of every arm joint, coordinate order (+-inf: none)."""
    lower, upper = [], []
    for arm, links, _ in desc.arm_links():
        if arm.urdf is None:
            lower += [-np.inf] * len(links)
            upper += [np.inf] * len(links)
        else:
            lower += [j.lower for j in arm.urdf.joints]
            upper += [j.upper for j in arm.urdf.joints]
    return np.array(lower, dtype=float), np.array(upper, dtype=float)


class RobotDynamics:
    """Dynamics of one robot description. Methods take and return paper-order vectors.

    Holds the immutable pinocchio model and its work buffer (``data``); not thread-safe.
    """

    def __init__(self, desc: RobotDescription):
        self.desc = desc
        self.model, self.ee_frames = build_model(desc)
        #: the first arm's end-effector frame id (the only one of a one-arm robot)
        self.ee_frame = self.ee_frames[0]
        self.data = self.model.createData()
        self.nq = self.model.nq
        self._perm = _chain_permutation(desc.n_joints)
        #: indices (paper order) of the coordinates that are angles (rad)
        self.angles = np.array([i for i, c in enumerate(desc.coordinates()) if c.unit == "rad"])
        #: position limits of the arm joints (rad or m; +-inf where the robot has none: DH rows)
        self.lower, self.upper = _limits(desc)

    @property
    def model_order(self) -> np.ndarray:
        """Indices that put a paper-order vector in the order of ``model``'s coordinates.

        ``q[dyn.model_order]`` is the configuration pinocchio takes for ``dyn.model`` (chain
        order: x, y, z, psi, theta, phi, then the arm's joints), for ``q`` of shape (nq,) or
        (T, nq). The map is its own inverse. A copy: changing it changes nothing here.
        """
        return self._perm.copy()

    def limit_violations(self, q) -> list[int]:
        """Indices (paper order) of the arm joints outside their position limits."""
        arm = np.asarray(q[N_BASE:])
        return [N_BASE + int(i) for i in np.flatnonzero((arm < self.lower) | (arm > self.upper))]

    def mass_matrix(self, q) -> np.ndarray:
        """Generalized inertia matrix H(q), symmetric (nq x nq; kg, kg m, kg m^2)."""
        p = self._perm
        h = pin.crba(self.model, self.data, q[p])
        h = np.triu(h) + np.triu(h, 1).T
        return h[np.ix_(p, p)]

    def bias_forces(self, q, qd) -> np.ndarray:
        """Coriolis and centrifugal forces C(q, qd) qd (N and N m), zero gravity."""
        p = self._perm
        return pin.nonLinearEffects(self.model, self.data, q[p], qd[p])[p]

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Generalized force H(q) qdd + C(q, qd) qd (recursive Newton-Euler)."""
        p = self._perm
        return pin.rnea(self.model, self.data, q[p], qd[p], qdd[p])[p]

    def forward_dynamics(self, q, qd, force) -> np.ndarray:
        """Generalized acceleration qdd = H^-1 (Q - C qd) (articulated-body algorithm)."""
        p = self._perm
        return pin.aba(self.model, self.data, q[p], qd[p], force[p])[p]

    def end_effector_position(self, q) -> np.ndarray:
        """End-effector position (m, inertial frame): origin of the last DH frame."""
        pin.forwardKinematics(self.model, self.data, q[self._perm])
        return pin.updateFramePlacement(self.model, self.data, self.ee_frame).translation.copy()

    def end_effector_state(self, q, qd, arm: int = 0) -> np.ndarray:
        """Pose and velocity of arm ``arm``'s end-effector frame, 12 numbers: position (m),
        orientation as the base's Euler angles phi, theta, psi (rad; R = Rz(psi) Ry(theta)
        Rx(phi), docs/conventions.md), velocity of its origin (m/s) and angular velocity
        (rad/s), all in the inertial frame."""
        p = self._perm
        frame = self.ee_frames[arm]
        pin.forwardKinematics(self.model, self.data, q[p], qd[p])
        pose = pin.updateFramePlacement(self.model, self.data, frame)
        twist = pin.getFrameVelocity(self.model, self.data, frame, pin.LOCAL_WORLD_ALIGNED)
        return np.concatenate((pose.translation, pin.rpy.matrixToRpy(pose.rotation),
                               twist.linear, twist.angular))

    def center_of_mass(self, q) -> np.ndarray:
        """System centre of mass (m, inertial frame)."""
        return pin.centerOfMass(self.model, self.data, q[self._perm]).copy()

    def momentum(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """Total linear momentum (kg m/s) and angular momentum about the system CoM (kg m^2/s),
        both in the inertial frame."""
        p = self._perm
        hg = pin.computeCentroidalMomentum(self.model, self.data, q[p], qd[p])
        return hg.linear.copy(), hg.angular.copy()

    def kinetic_energy(self, q, qd) -> float:
        """Kinetic energy T = qd^T H qd / 2 (J)."""
        p = self._perm
        return float(pin.computeKineticEnergy(self.model, self.data, q[p], qd[p]))
