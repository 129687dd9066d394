"""An arm described in URDF, read with pinocchio's own parser, for the free-flying base.

``read_arm`` parses the file with ``pinocchio.buildModelFromUrdf`` (fixed joints are merged by
pinocchio; joints listed as ``fixed_joints`` are locked at 0 with ``pinocchio.buildReducedModel``)
and keeps, per moving joint, what the plant needs: its kind, axis, placement in its parent's
frame, limits, and the mass properties of the body it carries. ``spacerobot.dynamics`` then
adds these joints after the six base joints, so the coordinates stay the paper's
``x y z phi theta psi`` followed by the arm's joints, in the file's order.

Supported: revolute, continuous (as an unbounded revolute angle: one coordinate, not pinocchio's
cos/sin pair) and prismatic joints in a tree. Refused with a message naming the joint: mimic,
floating, planar and any multi-DOF joint. Conventions: docs/conventions.md.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pinocchio as pin

from .parameters import ParameterError

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class ArmJoint:
    """One moving joint of a URDF arm.

    Attributes: ``name`` (the URDF joint name), ``kind`` ("revolute", "continuous" or
    "prismatic"), ``axis`` (unit vector in the joint frame), ``parent`` (index of the parent
    joint in the arm, -1 for the mount on the base), ``placement`` (4x4 pose of the joint frame
    in the parent joint's frame, or in the mount frame; m), ``lower``/``upper`` position limits
    (rad or m; +-inf if none), ``velocity`` and ``effort`` limits (rad/s or m/s, N m or N).
    """

    name: str
    kind: str
    axis: tuple[float, float, float]
    parent: int
    placement: tuple
    lower: float
    upper: float
    velocity: float
    effort: float

    @property
    def unit(self) -> str:
        """Unit of the joint coordinate: rad (revolute, continuous) or m (prismatic)."""
        return "m" if self.kind == "prismatic" else "rad"


@dataclass(frozen=True)
class UrdfArm:
    """The arm part of a robot built from URDF: the file, its joints, the end-effector frame
    (its pose in the frame of joint ``ee_joint``) and the joints locked at 0."""

    path: str
    joints: tuple[ArmJoint, ...]
    ee_frame: str
    ee_joint: int
    ee_placement: tuple
    fixed_joints: tuple[str, ...] = ()


def package_dirs() -> list[Path]:
    """Where ``package://<package>/...`` URDF paths are looked up: the folders of
    $ROS_PACKAGE_PATH, then example-robot-data's robots folder (a cmeel package beside
    pinocchio, when installed)."""
    import os

    dirs = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    robots = example_robot_data()
    return dirs + ([robots] if robots is not None else [])


def example_robot_data() -> Path | None:
    """The robots folder of example-robot-data (a cmeel package beside pinocchio), or None."""
    for parent in Path(pin.__file__).resolve().parents:
        candidate = parent / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    return None


def resolve(value: str, folder: Path) -> Path:
    """The file a robot file's ``urdf = value`` names: relative to the robot file's ``folder``,
    or ``package://<package>/<path>`` found in ``package_dirs()``. Raises ParameterError."""
    if not value.startswith("package://"):
        return Path(folder) / value
    rel = value.removeprefix("package://")
    for d in package_dirs():
        if (d / rel).is_file():
            return d / rel
    searched = ", ".join(map(str, package_dirs())) or "none ($ROS_PACKAGE_PATH is empty and " \
        "example-robot-data is not installed)"
    raise ParameterError(f"urdf = {value!r}: not found in the package folders ({searched})")


def _read_xml(path: Path) -> ET.Element:
    """The URDF's XML root, checked before pinocchio's parser sees the file: it exists, is
    well-formed XML without a DTD (no entities: no entity bomb, no external file), and its
    joints form a tree (each link the child of at most one joint). Raises ParameterError."""
    if not path.is_file():
        raise ParameterError(f"{path}: no such URDF file")
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the URDF ({exc.strerror})") from None
    if b"<!DOCTYPE" in text or b"<!ENTITY" in text:
        raise ParameterError(f"{path}: a URDF with a DTD or entities is refused (no <!DOCTYPE> "
                             "or <!ENTITY> is needed in a URDF)")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ParameterError(f"{path}: not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise ParameterError(f"{path}: the root element is <{root.tag}>, a URDF's is <robot>")
    parents: dict[str, str] = {}
    for joint in root.findall("joint"):  # <robot>'s own (a <transmission> names joints too)
        child = joint.find("child")
        link = child.get("link") if child is not None else None
        if link is None:
            continue  # pinocchio's parser reports a joint without a child
        if link in parents:
            raise ParameterError(
                f"{path}: link {link!r} is the child of joints {parents[link]!r} and "
                f"{joint.get('name')!r}: a closed kinematic chain (a loop), which is not "
                "supported (a URDF describes a tree)")
        parents[link] = joint.get("name")
    return root


def _mimic_joints(root: ET.Element) -> set[str]:
    """Names of the joints that carry a <mimic> element (pinocchio's parser ignores it)."""
    return {j.get("name") for j in root.findall("joint") if j.find("mimic") is not None}


def _kind_and_axis(joint, name: str) -> tuple[str, tuple]:
    short = joint.shortname()  # e.g. JointModelRZ, JointModelRUBX, JointModelPrismaticUnaligned
    kind = short.removeprefix("JointModel")
    if kind in ("RX", "RY", "RZ"):
        return "revolute", _AXES[kind[1]]
    if kind in ("RUBX", "RUBY", "RUBZ"):
        return "continuous", _AXES[kind[3]]
    if kind in ("PX", "PY", "PZ"):
        return "prismatic", _AXES[kind[1]]
    if kind in ("RevoluteUnaligned", "PrismaticUnaligned", "RevoluteUnboundedUnaligned"):
        axis = tuple(float(a) for a in joint.extract().axis)
        return {"RevoluteUnaligned": "revolute", "PrismaticUnaligned": "prismatic",
                "RevoluteUnboundedUnaligned": "continuous"}[kind], axis
    raise ParameterError(f"joint {name!r}: {short} is not supported (only revolute, continuous "
                         "and prismatic joints; floating, planar and multi-DOF joints are not)")


def read_arm(path: Path | str, ee_frame: str | None = None,
             fixed_joints: tuple[str, ...] = ()) -> tuple[UrdfArm, list[tuple]]:
    """Parse a URDF arm; return it and, per moving joint, its body's mass properties
    ``(mass, com (3,), inertia about the CoM (3, 3))`` in the joint frame (kg, m, kg m^2).

    ``ee_frame`` names the end-effector frame (default: the last frame of the file);
    ``fixed_joints`` are locked at 0 (e.g. a gripper's fingers). Raises ParameterError for an
    unreadable file or an unsupported joint.
    """
    path = Path(path)
    root = _read_xml(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError, OSError) as exc:
        raise ParameterError(f"{path}: not a URDF pinocchio can read ({exc})") from None
    unknown = [j for j in fixed_joints if not model.existJointName(j)]
    if unknown:
        raise ParameterError(f"{path}: fixed_joints {unknown} are not joints of the file")
    if fixed_joints:
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in fixed_joints],
                                      pin.neutral(model))
    mimic = _mimic_joints(root) - set(fixed_joints)
    joints, bodies = [], []
    for j in range(1, model.njoints):
        name = model.names[j]
        if name in mimic:
            raise ParameterError(f"{path}: joint {name!r} is a mimic joint, which is not "
                                 "supported (lock it with fixed_joints)")
        kind, axis = _kind_and_axis(model.joints[j], name)
        iq, iv = model.idx_qs[j], model.idx_vs[j]
        lower, upper = ((-np.inf, np.inf) if kind == "continuous"
                        else (float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])))
        joints.append(ArmJoint(
            name=name, kind=kind, axis=axis, parent=int(model.parents[j]) - 1,
            placement=tuple(map(tuple, model.jointPlacements[j].homogeneous)),
            lower=lower, upper=upper, velocity=float(model.velocityLimit[iv]),
            effort=float(model.effortLimit[iv])))
        inertia = model.inertias[j]
        bodies.append((float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia)))
    if not joints:
        raise ParameterError(f"{path}: the arm has no moving joint")
    if ee_frame is None:
        ee_frame = model.frames[len(model.frames) - 1].name
    if not model.existFrame(ee_frame):
        raise ParameterError(f"{path}: no frame {ee_frame!r} for the end effector")
    frame = model.frames[model.getFrameId(ee_frame)]
    arm = UrdfArm(path=str(path), joints=tuple(joints), ee_frame=ee_frame,
                  ee_joint=int(frame.parentJoint) - 1,
                  ee_placement=tuple(map(tuple, frame.placement.homogeneous)),
                  fixed_joints=tuple(fixed_joints))
    return arm, bodies


def joint_model(joint: ArmJoint):
    """The pinocchio joint of one arm joint (1 coordinate; continuous as a plain revolute)."""
    axis = np.asarray(joint.axis, dtype=float)
    aligned = {(1.0, 0.0, 0.0): "X", (0.0, 1.0, 0.0): "Y", (0.0, 0.0, 1.0): "Z"}.get(joint.axis)
    if joint.kind == "prismatic":
        return getattr(pin, f"JointModelP{aligned}")() if aligned \
            else pin.JointModelPrismaticUnaligned(axis)
    return getattr(pin, f"JointModelR{aligned}")() if aligned \
        else pin.JointModelRevoluteUnaligned(axis)
