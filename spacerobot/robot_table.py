"""The robot table: any robot the FMUs accept (DH rows or a URDF arm), lowered to plain data.

One lowering for both builds. ``spacerobot.dynamics.build_model`` builds the pinocchio model of
a ``RobotDescription``; ``robot_table`` writes down, as plain numbers and names, everything that
model is made of, so that another program (the native FMUs, ``native/``) can build the same
model without a URDF parser and without any robot compiled in. ``model_from_table`` is the
reference reading of the table (the C++ one, ``native/src/core/robot.cpp`` and
``dynamics.cpp``, follows it operation by operation); ``check`` proves a table reproduces
``build_model`` exactly before anything is built from it.

The table (a JSON-serialisable dict, ``FORMAT`` = 1):

* ``coordinates``, ``channels``: ``[name, unit]`` pairs, ``desc.coordinates()`` and
  ``desc.channels()`` (the base's six, then one per joint, in coordinate order);
* ``base``: ``{"parameters": "base"}``: the base body's mass properties are the parameters
  ``base.mass``, ``base.Ixx`` ... (about its CoM, in the base frame; the CoM is the origin);
* ``mounts``: a list, one per arm; each ``{"name", "position": [3 parameter names],
  "rotation": 3x3}``: the arm's root frame on the base at the position given by those
  parameters (``base.mount_x/y/z`` for one arm, ``<arm>.mount_x/y/z`` for several) with a
  fixed rotation (the arm's ``rotation``; the identity for one arm);
* ``joints``: in coordinate order (pinocchio adds them in this order after the six base
  joints); each ``{"name", "coordinate", "kind": "revolute" | "prismatic", "axis": "RX" ...
  "PZ" or a unit vector [x, y, z], "parent": index of the parent joint or -1 (the base),
  "placement", "body", "lower", "upper"}``. ``placement`` is one of ``{"dh": "link<k>"}`` (the
  constant part Tz(d) Tx(l) Rx(alpha) of link k's DH row, from its parameters ``link<k>.dh_*``),
  ``{"mount": m}`` (mount m's frame) or ``{"fixed": 4x4, "mount": m | None}`` (fixed numbers,
  composed as mount * fixed when a mount is named). ``body`` is ``{"parameters": "link<i>",
  "frame": "dh" | "joint"}``: the body's mass properties are the parameters ``link<i>.mass``,
  ``.Ixx`` ..., ``.com_x`` ... in the DH frame of that link (then moved to the joint frame with
  its own DH row) or in the joint frame. ``lower``/``upper``: position limits, None if none;
* ``end_effectors``: a list, one per arm; each ``{"name", "group", "attitude_group",
  "velocity_group", "angular_velocity_group", "parent", "placement"}``: an operational frame
  whose pose and velocity (``RobotDynamics.end_effector_state``) are the output groups named
  (``ee``, ``ee_attitude``, ``ee_velocity``, ``ee_angular_velocity``; with several arms
  ``ee.<arm>``, ...).

Which of these numbers are FMU parameters (tunable) and which are fixed: docs/fmus.md.
``to_text`` writes the table in the line format the native FMUs read (numbers as the bits of
the IEEE double, so that nothing is lost nor depends on a C locale).
"""
from __future__ import annotations

import struct
from typing import Mapping

import numpy as np
import pinocchio as pin

from .dynamics import build_model
from .parameters import ParameterError
from .robot import RobotDescription

FORMAT = 2  # 2: several arms' mounts, four output groups per end effector
KINDS = ("revolute", "prismatic")
AXES = {"RX": (1.0, 0.0, 0.0), "RY": (0.0, 1.0, 0.0), "RZ": (0.0, 0.0, 1.0),
        "PX": (1.0, 0.0, 0.0), "PY": (0.0, 1.0, 0.0), "PZ": (0.0, 0.0, 1.0)}
BODY_FIELDS = ("mass", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
#: URDF joint kinds and their table kind (continuous: one unbounded angle, as spacerobot.urdf)
_URDF_KINDS = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}


class TableError(ParameterError):
    """A robot the table cannot represent, or a table that fails its own check; the message
    names the robot file, the element and the reason."""


def _matrix(m) -> list:
    return [[float(x) for x in row] for row in np.asarray(m, dtype=float)]


def _source(desc: RobotDescription) -> str:
    return desc.arm.path if desc.arm is not None else "DH robot"


#: the output groups of an end effector, in RobotDynamics.end_effector_state's order; one arm:
#: ``ee``, ``ee_attitude``, ...; several: ``ee.<arm>``, ``ee_attitude.<arm>``, ...
EE_GROUPS = ("group", "attitude_group", "velocity_group", "angular_velocity_group")
EE_STEMS = ("ee", "ee_attitude", "ee_velocity", "ee_angular_velocity")


def robot_table(desc: RobotDescription, source: str | None = None) -> dict:
    """Lower ``desc`` (as ``build_model`` builds it) to the table described above: one mount
    and one end effector per arm (``desc.chains()``), the arms' joints in coordinate order.

    ``source`` names the robot file in messages. Raises TableError for a joint kind the table
    has no word for."""
    source = source or _source(desc)
    coordinates = desc.coordinates()
    mounts, joints, ees = [], [], []
    for m, (arm, links, first) in enumerate(desc.arm_links()):
        prefix = f"{arm.name}." if arm.name else ""
        position = ([f"{arm.name}.mount_{a}" for a in "xyz"] if desc.arms
                    else [f"base.mount_{a}" for a in "xyz"])
        mounts.append({"name": arm.name or "arm", "position": position,
                       "rotation": _matrix(arm.rotation)})
        add = _dh_arm if arm.urdf is None else _urdf_arm
        joints_of_arm, ee = add(source, arm, links, first, m, prefix, coordinates)
        joints += joints_of_arm
        suffix = f".{arm.name}" if arm.name else ""
        ee.update({key: stem + suffix for key, stem in zip(EE_GROUPS, EE_STEMS)})
        ees.append(ee)
    return {"format": FORMAT, "robot": source,
            "coordinates": [[c.name, c.unit] for c in coordinates],
            "channels": [[c.name, c.unit] for c in desc.channels()],
            "base": {"parameters": "base"}, "mounts": mounts, "joints": joints,
            "end_effectors": ees}


def _dh_arm(source, arm, links, first: int, m: int, prefix: str, coordinates):
    """The joints and end effector of an arm of DH rows (global link numbers first + k)."""
    joints = []
    for k in range(1, len(links) + 1):
        i = first + k
        joints.append({
            "name": f"{prefix}joint{k}", "coordinate": coordinates[5 + i].name,
            "kind": "revolute", "axis": "RZ", "parent": -1 if k == 1 else i - 2,
            "placement": {"mount": m} if k == 1 else {"dh": f"link{i - 1}"},
            "body": {"parameters": f"link{i}", "frame": "dh"}, "lower": None, "upper": None})
    last = first + len(links)
    ee = {"name": f"{prefix}end_effector", "parent": last - 1, "placement": {"dh": f"link{last}"}}
    return joints, ee


def _urdf_arm(source, arm, links, first: int, m: int, prefix: str, coordinates):
    """The joints and end effector of a URDF arm (its parents offset by ``first``)."""
    joints = []
    for k, joint in enumerate(arm.urdf.joints, start=1):
        i = first + k
        kind = _URDF_KINDS.get(joint.kind)
        if kind is None:
            raise TableError(f"{source}: joint {joint.name!r}: kind {joint.kind!r} is not in "
                             f"the robot table's format (revolute, continuous, prismatic)")
        axis = tuple(float(a) for a in joint.axis)
        aligned = {v: key for key, v in AXES.items() if key[0] == kind[0].upper()}.get(axis)
        joints.append({
            "name": prefix + joint.name, "coordinate": coordinates[5 + i].name, "kind": kind,
            "axis": aligned or list(axis),
            "parent": -1 if joint.parent < 0 else first + joint.parent,
            "placement": {"fixed": _matrix(joint.placement),
                          "mount": m if joint.parent < 0 else None},
            "body": {"parameters": f"link{i}", "frame": "joint"},
            "lower": None if joint.lower == -np.inf else float(joint.lower),
            "upper": None if joint.upper == np.inf else float(joint.upper)})
    urdf = arm.urdf
    ee = {"name": f"{prefix}end_effector",
          "parent": -1 if urdf.ee_joint < 0 else first + urdf.ee_joint,
          "placement": {"fixed": _matrix(urdf.ee_placement),
                        "mount": m if urdf.ee_joint < 0 else None}}
    return joints, ee


# -- the reference reading: the pinocchio model of a table -------------------------------------
def _inertia(values: Mapping[str, float], prefix: str) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = (float(values[f"{prefix}.{k}"]) for k in BODY_FIELDS[1:])
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def _dh(values: Mapping[str, float], prefix: str) -> pin.SE3:
    alpha, l, d = (float(values[f"{prefix}.dh_{k}"]) for k in ("alpha", "l", "d"))
    ca, sa = np.cos(alpha), np.sin(alpha)
    return pin.SE3(np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]]), np.array([l, 0.0, d]))


def _mount(table: dict, values: Mapping[str, float], m: int) -> pin.SE3:
    mount = table["mounts"][m]
    return pin.SE3(np.array(mount["rotation"], dtype=float),
                   np.array([float(values[p]) for p in mount["position"]]))


def _placement(table: dict, values: Mapping[str, float], spec: dict) -> pin.SE3:
    if "dh" in spec:
        return _dh(values, spec["dh"])
    if "fixed" in spec:
        fixed = pin.SE3(np.array(spec["fixed"], dtype=float))
        return fixed if spec.get("mount") is None else _mount(table, values, spec["mount"]) * fixed
    return _mount(table, values, spec["mount"])


def _joint_model(joint: dict):
    axis = joint["axis"]
    if isinstance(axis, str):
        return getattr(pin, f"JointModel{axis}")()
    vector = np.array(axis, dtype=float)
    return (pin.JointModelPrismaticUnaligned(vector) if joint["kind"] == "prismatic"
            else pin.JointModelRevoluteUnaligned(vector))


def model_from_table(table: dict, values: Mapping[str, float]) -> tuple[pin.Model, list[int]]:
    """The pinocchio model of ``table`` with the parameter values ``values``
    (``desc.to_parameters()``); return it and the end-effector frame ids."""
    model = pin.Model()
    model.gravity = pin.Motion.Zero()
    parent = 0
    for name, joint in (("base_x", pin.JointModelPX()), ("base_y", pin.JointModelPY()),
                        ("base_z", pin.JointModelPZ()), ("base_yaw", pin.JointModelRZ()),
                        ("base_pitch", pin.JointModelRY()), ("base_roll", pin.JointModelRX())):
        parent = model.addJoint(parent, joint, pin.SE3.Identity(), name)
    base_joint = parent
    base = table["base"]["parameters"]
    model.appendBodyToJoint(base_joint, pin.Inertia(float(values[f"{base}.mass"]), np.zeros(3),
                                                    _inertia(values, base)), pin.SE3.Identity())
    ids = []
    for joint in table["joints"]:
        parent = base_joint if joint["parent"] < 0 else ids[joint["parent"]]
        jid = model.addJoint(parent, _joint_model(joint),
                             _placement(table, values, joint["placement"]), joint["name"])
        body = joint["body"]["parameters"]
        inertia = pin.Inertia(float(values[f"{body}.mass"]),
                              np.array([float(values[f"{body}.com_{a}"]) for a in "xyz"]),
                              _inertia(values, body))
        if joint["body"]["frame"] == "dh":
            inertia = _dh(values, body).act(inertia)
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        ids.append(jid)
    frames = []
    for ee in table["end_effectors"]:
        parent = base_joint if ee["parent"] < 0 else ids[ee["parent"]]
        frames.append(model.addFrame(pin.Frame(ee["name"], parent,
                                               _placement(table, values, ee["placement"]),
                                               pin.FrameType.OP_FRAME)))
    return model, frames


# -- the table's own check -------------------------------------------------------------------
def _rotation_error(r) -> str | None:
    r = np.asarray(r, dtype=float)
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        return "not a finite 3x3 matrix"
    if np.max(np.abs(r.T @ r - np.eye(3))) > 1e-9 or np.linalg.det(r) <= 0:
        return "not a rotation (R^T R != I or det R <= 0)"
    return None


def _check_placement(source: str, where: str, spec: dict, table: dict) -> None:
    keys = set(spec) - {"mount"} if "fixed" in spec else set(spec)
    if keys not in ({"dh"}, {"fixed"}, {"mount"}):
        raise TableError(f"{source}: {where}: placement {spec!r} is none of dh, mount, fixed")
    m = spec.get("mount")
    if m is not None and not (isinstance(m, int) and 0 <= m < len(table["mounts"])):
        raise TableError(f"{source}: {where}: mount {m!r} is not one of the table's mounts")
    if "fixed" in spec:
        h = np.asarray(spec["fixed"], dtype=float)
        if h.shape != (4, 4) or not np.array_equal(h[3], [0.0, 0.0, 0.0, 1.0]):
            raise TableError(f"{source}: {where}: fixed placement is not a 4x4 homogeneous matrix")
        why = _rotation_error(h[:3, :3])
        if why or not np.all(np.isfinite(h[:3, 3])):
            raise TableError(f"{source}: {where}: fixed placement: {why or 'translation not finite'}")


def check_table(table: dict) -> None:
    """Raise TableError unless ``table`` is well formed (kinds, axes, a tree in coordinate
    order, rotations, names): what the native reader assumes."""
    source = table.get("robot", "robot table")
    if table.get("format") != FORMAT:
        raise TableError(f"{source}: format {table.get('format')!r}: this reader knows {FORMAT}")
    joints = table["joints"]
    if not joints:
        raise TableError(f"{source}: joints: the arm has no moving joint")
    if len(table["coordinates"]) != 6 + len(joints) or len(table["channels"]) != 6 + len(joints):
        raise TableError(f"{source}: coordinates/channels: need 6 + {len(joints)} of each")
    for what in ("coordinates", "channels"):
        names = [c[0] for c in table[what]]
        if len(set(names)) != len(names) or any(not n or any(ch.isspace() for ch in n) for n in names):
            raise TableError(f"{source}: {what}: names must be unique and without spaces")
    for k, mount in enumerate(table["mounts"]):
        why = _rotation_error(mount["rotation"])
        if why:
            raise TableError(f"{source}: mount {mount['name']!r}: rotation {why}")
    words = [j["name"] for j in joints] + [e["name"] for e in table["end_effectors"]] \
        + [e[key] for e in table["end_effectors"] for key in EE_GROUPS] \
        + [m["name"] for m in table["mounts"]]
    for word in words:
        if not word or any(ch.isspace() for ch in word):
            raise TableError(f"{source}: name {word!r}: the table's names must be non-empty "
                             "and without spaces (the native FMUs read them as words)")
    for i, joint in enumerate(joints):
        where = f"joint {joint['name']!r}"
        if joint["kind"] not in KINDS:
            raise TableError(f"{source}: {where}: kind {joint['kind']!r} is not one of {KINDS}")
        axis = joint["axis"]
        if isinstance(axis, str):
            if axis not in AXES or axis[0] != joint["kind"][0].upper():
                raise TableError(f"{source}: {where}: axis {axis!r} does not fit a {joint['kind']} joint")
        else:
            a = np.asarray(axis, dtype=float)
            if a.shape != (3,) or not np.all(np.isfinite(a)) or abs(np.linalg.norm(a) - 1) > 1e-9:
                raise TableError(f"{source}: {where}: axis {axis!r} is not a unit vector")
        if not (isinstance(joint["parent"], int) and -1 <= joint["parent"] < i):
            raise TableError(f"{source}: {where}: parent {joint['parent']!r} is not an earlier "
                             "joint or -1 (the joints must form a tree in coordinate order)")
        _check_placement(source, where, joint["placement"], table)
        if joint["body"]["frame"] not in ("dh", "joint"):
            raise TableError(f"{source}: {where}: body frame {joint['body']['frame']!r}")
        lo, hi = joint["lower"], joint["upper"]
        if lo is not None and hi is not None and not lo <= hi:
            raise TableError(f"{source}: {where}: limits [{lo!r}, {hi!r}] are empty")
    groups = [ee[key] for ee in table["end_effectors"] for key in EE_GROUPS]
    if not groups or len(set(groups)) != len(groups):
        raise TableError(f"{source}: end_effectors: need at least one, with distinct groups")
    for ee in table["end_effectors"]:
        if not (isinstance(ee["parent"], int) and -1 <= ee["parent"] < len(joints)):
            raise TableError(f"{source}: end effector {ee['name']!r}: parent {ee['parent']!r}")
        _check_placement(source, f"end effector {ee['name']!r}", ee["placement"], table)


def _same_model(a: pin.Model, b: pin.Model) -> str | None:
    """Why two models differ (joints, placements, inertias, frames), or None: exact equality."""
    if a.nq != b.nq or a.njoints != b.njoints or list(a.names) != list(b.names):
        return f"joints {list(a.names)} != {list(b.names)}"
    for j in range(a.njoints):
        if a.joints[j].shortname() != b.joints[j].shortname() or a.parents[j] != b.parents[j]:
            return f"joint {a.names[j]}: kind or parent differs"
        if not np.array_equal(a.jointPlacements[j].homogeneous, b.jointPlacements[j].homogeneous):
            return f"joint {a.names[j]}: placement differs"
        ia, ib = a.inertias[j], b.inertias[j]
        if not (ia.mass == ib.mass and np.array_equal(ia.lever, ib.lever)
                and np.array_equal(ia.inertia, ib.inertia)):
            return f"body of joint {a.names[j]}: inertia differs"
    for f in range(len(b.frames)):
        fa, fb = a.frames[f], b.frames[f]
        if fa.name != fb.name or fa.parentJoint != fb.parentJoint or \
                not np.array_equal(fa.placement.homogeneous, fb.placement.homogeneous):
            return f"frame {fb.name}: differs"
    return None


def check(desc: RobotDescription, table: dict | None = None, samples: int = 3) -> dict:
    """The table of ``desc``, checked: well formed, and its model equals ``build_model(desc)``
    exactly (joints, placements, inertias, the end-effector frame; the mass matrix bit for bit
    at ``samples`` fixed random configurations). Raises TableError naming the robot."""
    table = robot_table(desc) if table is None else table
    check_table(table)
    source = table["robot"]
    model, frames = model_from_table(table, desc.to_parameters())
    reference, ees = build_model(desc)
    why = _same_model(model, reference)
    if why is None and frames != ees:
        why = "end-effector frame indices differ"
    if why is None:
        rng = np.random.default_rng(24)
        da, db = model.createData(), reference.createData()
        for _ in range(samples):
            q = rng.uniform(-1.0, 1.0, model.nq)
            if not np.array_equal(pin.crba(model, da, q), pin.crba(reference, db, q)):
                why = "mass matrix differs"
                break
    if why:
        raise TableError(f"{source}: the robot table does not reproduce the model: {why}")
    return table


# -- the line format the native FMUs read (native/src/core/robot.cpp) -------------------------
def _bits(x: float | None, missing: float) -> str:
    """The IEEE bits of a double as 16 hex digits (exact, locale-free)."""
    return "%016x" % struct.unpack("<Q", struct.pack("<d", missing if x is None else float(x)))[0]


def _placement_text(spec: dict) -> str:
    if "dh" in spec:
        return f"dh {spec['dh']}"
    if "fixed" in spec:
        m = -1 if spec.get("mount") is None else spec["mount"]
        return f"fixed {m} " + " ".join(_bits(x, 0.0) for row in spec["fixed"] for x in row)
    return f"mount {spec['mount']}"


def to_text(table: dict) -> str:
    """The table in the native FMUs' line format: one record per line, space-separated tokens,
    numbers as ``%016x`` of their IEEE bits (``-`` never: absent limits are +-inf)::

        robot-table 1
        coordinate NAME UNIT          (6 + n, in order)
        channel NAME UNIT             (6 + n, in order)
        base PREFIX
        mount NAME PX PY PZ R00 R01 ... R22          (position parameter names, rotation bits)
        joint NAME COORD KIND AXIS PARENT PLACEMENT BODY FRAME LOWER UPPER
        ee NAME GROUP ATTITUDE_GROUP VELOCITY_GROUP ANGULAR_VELOCITY_GROUP PARENT PLACEMENT

    AXIS is X, Y or Z, or ``U AX AY AZ``; PLACEMENT is ``dh PREFIX``, ``mount M`` or ``fixed M
    H00 ... H33`` (M = -1: no mount)."""
    lines = [f"robot-table {FORMAT}"]
    lines += [f"coordinate {n} {u}" for n, u in table["coordinates"]]
    lines += [f"channel {n} {u}" for n, u in table["channels"]]
    lines.append(f"base {table['base']['parameters']}")
    for mount in table["mounts"]:
        lines.append(f"mount {mount['name']} " + " ".join(mount["position"]) + " "
                     + " ".join(_bits(x, 0.0) for row in mount["rotation"] for x in row))
    for j in table["joints"]:
        axis = j["axis"][1] if isinstance(j["axis"], str) else \
            "U " + " ".join(_bits(a, 0.0) for a in j["axis"])
        lines.append(f"joint {j['name']} {j['coordinate']} {j['kind']} {axis} {j['parent']} "
                     f"{_placement_text(j['placement'])} {j['body']['parameters']} "
                     f"{j['body']['frame']} {_bits(j['lower'], -np.inf)} {_bits(j['upper'], np.inf)}")
    for ee in table["end_effectors"]:
        groups = " ".join(ee[key] for key in EE_GROUPS)
        lines.append(f"ee {ee['name']} {groups} {ee['parent']} {_placement_text(ee['placement'])}")
    return "\n".join(lines) + "\n"
