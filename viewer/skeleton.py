"""What the viewers draw of a robot, derived from its pinocchio model alone.

Nothing here knows the paper's robot: the drawing is read off the model's joints, bodies and
frames, so a robot of any size (or one read from a URDF) is drawn the same way.

- The **base** is the first body of the kinematic tree (the first joint that carries mass): a
  box in the body's principal axes, centred on its CoM, with the proportions of the uniform box
  of the same inertia, scaled so that the points where the arm is mounted lie on its surface.
- Every other joint is a **sphere** at its origin, and each moving body is a set of **sticks**
  from its joint's origin to the origins of its child joints and to the operational frames
  fixed to it (the end effector).
- The **end effector** is a named frame of the model (default: its last operational frame,
  else its last frame).
- **Meshes** (optional, ``viewer.meshes``): the robot's own geometry, each fixed to a joint;
  the viewers draw a joint's meshes instead of its sticks and sphere.

All positions are in metres, in the model's world (inertial) frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

#: Frame types that end a stick: an operational frame (the end effector) or a fixed joint
#: (a URDF link merged into its parent).
_STICK_ENDS = (pin.FrameType.OP_FRAME, pin.FrameType.FIXED_JOINT)
_TINY = 1e-9  # m: shorter segments or offsets are treated as zero


@dataclass(frozen=True)
class Stick:
    """A segment fixed to joint ``joint``: from ``start`` to ``end`` (m, in the joint's frame)."""

    joint: int
    start: np.ndarray
    end: np.ndarray


@dataclass(frozen=True)
class BaseBox:
    """The base drawn as a box fixed to joint ``joint``: its pose in the joint frame and its full
    side lengths (m) along the box's own x, y, z axes."""

    joint: int
    placement: pin.SE3
    size: np.ndarray


class Skeleton:
    """The drawable parts of a pinocchio model and their poses for given configurations.

    Parameters
    ----------
    model : pinocchio.Model
        The robot; only joints, inertias and frames are read. Not modified.
    end_effector : str, optional
        Name of the end-effector frame; default the model's last operational frame, else its
        last frame (a URDF's last link).
    meshes : sequence of viewer.meshes.LinkMesh, optional
        The robot's visual meshes, each fixed to a joint of ``model`` (default none).

    Attributes
    ----------
    base : BaseBox
        The base body.
    sticks : list of Stick
        The links, one or more sticks per moving body after the base.
    joints : list of int
        Joints drawn as spheres (every joint after the base joint that carries a stick).
    ee_frame : int
        Frame id of the end effector.
    meshes : tuple of LinkMesh
        The visual meshes (empty: sticks only).
    bare : list of int
        Indices into ``sticks`` of the sticks the viewers draw: those of joints without a mesh.
    length : float
        Characteristic size of the robot (m): base diagonal plus the length of all sticks; the
        viewers scale stick radii and camera distance with it.
    """

    def __init__(self, model: pin.Model, end_effector: str | None = None, meshes=()):
        self.model = model
        self.data = model.createData()
        self.ee_frame = _end_effector_frame(model, end_effector)
        base_joint = _base_joint(model)
        children = _children(model)
        self.sticks = []
        for j in range(base_joint + 1, model.njoints):
            ends = [model.jointPlacements[c].translation for c in children[j]]
            ends += [f.placement.translation for f in model.frames
                     if f.parentJoint == j and f.type in _STICK_ENDS]
            self.sticks += [Stick(j, np.zeros(3), np.array(e)) for e in ends
                            if np.linalg.norm(e) > _TINY]
        self.joints = sorted({s.joint for s in self.sticks})
        self.meshes = tuple(meshes)
        dressed = {m.joint for m in self.meshes}
        self.bare = [i for i, s in enumerate(self.sticks) if s.joint not in dressed]
        mounts = [model.jointPlacements[c].translation for c in _moving_descendants(
            model, children, base_joint)]
        self.base = _base_box(model, base_joint, mounts)
        self.length = float(np.linalg.norm(self.base.size)
                            + sum(np.linalg.norm(s.end - s.start) for s in self.sticks))

    # -- poses ---------------------------------------------------------------------------
    def joint_poses(self, q_model) -> list[pin.SE3]:
        """World poses of every joint (index = joint id) for one configuration in model order."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q_model, dtype=float))
        return [pin.SE3(m) for m in self.data.oMi]

    def end_effector(self, q_model) -> np.ndarray:
        """End-effector position (m, world frame) for one configuration in model order."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q_model, dtype=float))
        return pin.updateFramePlacement(self.model, self.data, self.ee_frame).translation.copy()

    def end_effector_path(self, q_model) -> np.ndarray:
        """End-effector positions (m, world frame), shape (T, 3), for configurations (T, nq)."""
        return np.array([self.end_effector(q) for q in np.atleast_2d(q_model)])

    def stick_points(self, q_model) -> np.ndarray:
        """World end points of every stick, shape (n_sticks, 2, 3) (m), for one configuration."""
        poses = self.joint_poses(q_model)
        return np.array([[poses[s.joint].act(s.start), poses[s.joint].act(s.end)]
                         for s in self.sticks]).reshape(len(self.sticks), 2, 3)

    def mesh_poses(self, q_model) -> list[pin.SE3]:
        """World poses of the mesh frames (one per ``meshes``) for one configuration."""
        poses = self.joint_poses(q_model)
        return [poses[m.joint] * m.placement for m in self.meshes]

    def base_corners(self, q_model) -> np.ndarray:
        """World positions of the base box's 8 corners, shape (8, 3) (m), for one configuration.

        Corner k has the signs of the bits of k along the box's x, y, z (bit 0 = x)."""
        pose = self.joint_poses(q_model)[self.base.joint] * self.base.placement
        signs = np.array([[(k >> b & 1) * 2 - 1 for b in range(3)] for k in range(8)], float)
        return (pose.rotation @ (signs * self.base.size / 2).T).T + pose.translation


#: The six faces of a box as corner indices (see Skeleton.base_corners), outward order.
BOX_FACES = ((0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5))


def _end_effector_frame(model: pin.Model, name: str | None) -> int:
    if name is not None:
        if not model.existFrame(name):
            raise ValueError(f"end_effector = {name!r}: the model has no such frame "
                             f"(frames: {', '.join(f.name for f in model.frames)})")
        return model.getFrameId(name)
    ops = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.OP_FRAME]
    return ops[-1] if ops else len(model.frames) - 1


def _base_joint(model: pin.Model) -> int:
    """The first joint (in tree order) that carries a body with mass: the free-flying base."""
    for j in range(1, model.njoints):
        if model.inertias[j].mass > 0:
            return j
    raise ValueError("the model has no body with mass: nothing to draw")


def _children(model: pin.Model) -> list[list[int]]:
    out: list[list[int]] = [[] for _ in range(model.njoints)]
    for j in range(1, model.njoints):
        out[model.parents[j]].append(j)
    return out


def _moving_descendants(model, children, j) -> list[int]:
    """Child joints of ``j`` placed away from it; joints at its origin are looked through (a
    chain of 1-DOF joints standing for one joint)."""
    out = []
    for c in children[j]:
        if np.linalg.norm(model.jointPlacements[c].translation) > _TINY:
            out.append(c)
        else:
            out += _moving_descendants(model, children, c)
    return out


def _base_box(model: pin.Model, joint: int, mounts) -> BaseBox:
    """Box of the base body: uniform box of the same mass and principal moments, scaled so the
    farthest mount point is on its surface (unscaled when nothing is mounted)."""
    inertia = model.inertias[joint]
    moments, axes = np.linalg.eigh(inertia.inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    # uniform box: I_x = m (b^2 + c^2) / 12  =>  a^2 = 6 (I_y + I_z - I_x) / m
    sides2 = 6.0 * (moments.sum() - 2.0 * moments) / inertia.mass
    size = np.sqrt(np.maximum(sides2, 1e-6 * sides2.max()))
    placement = pin.SE3(axes, inertia.lever.copy())
    if mounts:
        local = np.array([placement.actInv(pin.SE3(np.eye(3), np.asarray(m))).translation
                          for m in mounts])
        size = size * np.max(np.abs(local) / (size / 2))
    return BaseBox(joint, placement, size)
