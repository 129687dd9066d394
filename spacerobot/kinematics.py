"""Forward kinematics of the arm by the DH chain of Eq. 3 and Table 3, in plain numpy.

Independent of the dynamics engine (which builds its own pinocchio model), so the two can be
checked against each other. Frames: docs/conventions.md, section "Frames".
"""
from __future__ import annotations

import numpy as np

from .attitude import rotation_matrix
from .robot import DH, RobotDescription


def dh_transform(theta: float, dh: DH) -> np.ndarray:
    """Homogeneous transform T_i = Rz(theta) Tz(d) Tx(l) Rx(alpha) of Eq. 3 (4x4, m and rad)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(dh.alpha), np.sin(dh.alpha)
    return np.array([[ct, -st * ca, st * sa, dh.l * ct],
                     [st, ct * ca, -ct * sa, dh.l * st],
                     [0.0, sa, ca, dh.d],
                     [0.0, 0.0, 0.0, 1.0]])


def base_transform(q) -> np.ndarray:
    """Pose of the base body frame in the inertial frame (4x4) for q = [x, y, z, phi, theta, psi, ...]."""
    t = np.eye(4)
    t[:3, :3] = rotation_matrix(q[3:6])
    t[:3, 3] = q[0:3]
    return t


def frame_transforms(desc: RobotDescription, q) -> list[np.ndarray]:
    """Poses in the inertial frame of [base, DH frame 0 (mount), DH frame 1, ..., DH frame n].

    DH frame n's origin is the end effector.
    """
    t = base_transform(q)
    mount = np.eye(4)
    mount[:3, 3] = desc.mount
    frames = [t, t @ mount]
    for theta, link in zip(q[6:], desc.links):
        frames.append(frames[-1] @ dh_transform(theta, link.dh))
    return frames


def end_effector_position(desc: RobotDescription, q) -> np.ndarray:
    """End-effector position (m, inertial frame): origin of DH frame n."""
    return frame_transforms(desc, q)[-1][:3, 3]


def link_com_positions(desc: RobotDescription, q) -> np.ndarray:
    """Inertial positions of [base CoM, link 1 CoM, ..., link n CoM] (m), shape (n + 1, 3)."""
    frames = frame_transforms(desc, q)
    coms = [frames[0][:3, 3]]
    for i, link in enumerate(desc.links):
        f = frames[i + 2]
        coms.append(f[:3, :3] @ np.asarray(link.com) + f[:3, 3])
    return np.array(coms)
