"""The robot description: masses, inertias and geometry of the base and the three links.

One source of truth for the plant, the controller's nominal model, the tests and the docs.
The nominal values (Tables 2 and 3 of the paper) live in ``data/robot.toml``; frames and the
choices the paper leaves open are fixed in ``docs/conventions.md``.

A description is exposed as named scalar parameters (``base.mass``, ``link2.Iyy``,
``link1.dh_alpha`` ...), declared once in ``RobotDescription.parameters`` (see
``spacerobot.parameters``); the names of its generalized coordinates and actuation channels
follow from it (``coordinates``, ``channels``): nothing is sized by a literal.
"""
from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

import numpy as np

from .parameters import Parameter, ParameterError, apply
from .parameters import values as parameter_values

if TYPE_CHECKING:  # spacerobot.urdf imports pinocchio's parser only when a robot has an arm
    from . import urdf

NOMINAL_FILE = Path(__file__).with_name("data") / "robot.toml"
N_BASE = 6  # base coordinates x, y, z, phi, theta, psi


@dataclass(frozen=True)
class Coordinate:
    """One generalized coordinate (or actuation channel): name, unit, meaning."""

    name: str
    unit: str
    meaning: str


#: The base's six coordinates, paper order (Eq. 1): CoM position, then roll, pitch, yaw.
BASE_COORDINATES = (
    Coordinate("x", "m", "base CoM x (inertial)"), Coordinate("y", "m", "base CoM y (inertial)"),
    Coordinate("z", "m", "base CoM z (inertial)"), Coordinate("phi", "rad", "base roll phi"),
    Coordinate("theta", "rad", "base pitch theta"), Coordinate("psi", "rad", "base yaw psi"))
#: The base's six actuation channels: force (inertial frame), torque about the CoM (body frame).
BASE_CHANNELS = tuple(
    [Coordinate(f"force_{a}", "N", f"base force {a} (inertial frame)") for a in "xyz"]
    + [Coordinate(f"torque_{a}", "N.m", f"base torque {a} about the base CoM (body frame)")
       for a in "xyz"])


def _check_finite(names, values) -> None:
    """Raise ParameterError naming the first non-finite value (names and values zip)."""
    names = [names] if isinstance(names, str) else names
    for name, v in zip(names, np.atleast_1d(np.asarray(values, dtype=float))):
        if not math.isfinite(v):
            raise ParameterError(f"{name} = {float(v)!r}: must be a finite number")


@dataclass(frozen=True)
class RigidBody:
    """Mass properties of one body.

    Attributes
    ----------
    mass : float
        Mass (kg), > 0.
    inertia : tuple of 3 float
        Principal-frame diagonal (Ixx, Iyy, Izz) about the CoM, in the body frame (kg m^2).
    products : tuple of 3 float
        Products of inertia (Ixy, Ixz, Iyz) in the same frame (kg m^2), usually 0.
    """

    mass: float
    inertia: tuple[float, float, float]
    products: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def inertia_matrix(self) -> np.ndarray:
        """Return the 3x3 inertia tensor about the CoM in the body frame (kg m^2)."""
        ixx, iyy, izz = self.inertia
        ixy, ixz, iyz = self.products
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)

    def validate(self, name: str) -> None:
        """Raise ParameterError unless mass > 0 and the inertia is physical.

        Physical means: finite, symmetric positive definite, and the principal moments satisfy
        the triangle inequality I1 + I2 >= I3 (every real mass distribution does).
        """
        _check_finite(f"{name}.mass", self.mass)
        _check_finite([f"{name}.{k}" for k in ("Ixx", "Iyy", "Izz")], self.inertia)
        _check_finite([f"{name}.{k}" for k in ("Ixy", "Ixz", "Iyz")], self.products)
        if self.mass <= 0:
            raise ParameterError(f"{name}.mass = {self.mass!r}: must be > 0 kg")
        moments = np.linalg.eigvalsh(self.inertia_matrix())
        if moments[0] <= 0:
            raise ParameterError(
                f"{name}.inertia = {self.inertia!r}, products = {self.products!r}: "
                f"not positive definite (smallest principal moment {moments[0]:.6g} kg m^2)")
        tol = 1e-12 * moments[-1]
        if moments[0] + moments[1] < moments[2] - tol:
            raise ParameterError(
                f"{name}.inertia = {self.inertia!r}, products = {self.products!r}: principal "
                f"moments {tuple(np.round(moments, 12))} violate the triangle inequality "
                "I1 + I2 >= I3")


    def parameters(self, name: str, frame: str) -> list[Parameter]:
        """The body's scalar parameters ``<name>.mass``, ``<name>.Ixx`` ... (see module doc)."""
        out = [Parameter(f"{name}.mass", "kg", f"Mass of the {name}", float(self.mass), ("mass",))]
        for field, values in (("inertia", ("Ixx", "Iyy", "Izz")),
                              ("products", ("Ixy", "Ixz", "Iyz"))):
            for i, key in enumerate(values):
                out.append(Parameter(f"{name}.{key}", "kg.m2",
                                     f"{key} of the {name} about its CoM, in the {frame}",
                                     float(getattr(self, field)[i]), (field, i)))
        return out


@dataclass(frozen=True)
class DH:
    """Denavit-Hartenberg parameters of one joint, T = Rz(theta) Tz(d) Tx(l) Rx(alpha).

    Attributes: ``alpha`` link twist (rad), ``l`` link length along x (m), ``d`` offset along z (m).
    """

    alpha: float
    l: float
    d: float

    def validate(self, name: str) -> None:
        """Raise ParameterError unless every DH value is finite."""
        for field in ("alpha", "l", "d"):
            _check_finite(f"{name}.dh_{field}", getattr(self, field))


@dataclass(frozen=True)
class Link:
    """One arm link: its mass properties and CoM position (m) in its frame (DH frame i, or the
    joint frame of a URDF arm), and its DH row (None for a URDF arm)."""

    body: RigidBody
    com: tuple[float, float, float]
    dh: DH | None = None


IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class Arm:
    """One arm (a kinematic chain) mounted on the base, in a robot with several arms.

    Attributes
    ----------
    name : str
        The arm's name (letters, digits, ``_``); its coordinates, channels, mount parameters and
        end-effector outputs are prefixed with it (``left.th1``, ``ee.left.x``).
    mount : tuple of 3 float
        Origin of the arm's root frame in the base body frame (m): FMU parameters
        ``<name>.mount_x`` ... .
    rotation : 3x3 tuple
        Orientation of the root frame in the base body frame (columns: its axes), fixed.
    links : int
        Number of its links: they are the next ``links`` entries of ``RobotDescription.links``.
    urdf : spacerobot.urdf.UrdfArm or None
        The arm's joints when it comes from a URDF file; None for DH rows.
    """

    name: str
    mount: tuple[float, float, float]
    rotation: tuple = IDENTITY
    links: int = 0
    urdf: "urdf.UrdfArm | None" = None


def _check_rotation(name: str, rotation) -> None:
    """Raise ParameterError unless ``rotation`` is a proper rotation matrix (to 1e-9)."""
    r = np.asarray(rotation, dtype=float)
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise ParameterError(f"{name}.rotation = {rotation!r}: must be a 3x3 matrix of finite numbers")
    error = float(np.max(np.abs(r @ r.T - np.eye(3))))
    det = float(np.linalg.det(r))
    if error > 1e-9 or det < 0:
        raise ParameterError(f"{name}.rotation: not a rotation (max |R R^T - I| = {error:.3g}, "
                             f"det R = {det:.6g}; need an orthonormal matrix with det +1)")


@dataclass(frozen=True)
class RobotDescription:
    """The whole robot: base body, joint-1 mount point in the base frame (m), links 1..n.

    ``task`` holds the robot file's ``[task]`` section: the defaults of the blocks built for
    this robot (manoeuvre, gains, disturbance; ``spacerobot.config``). It is not part of the
    mechanics: two descriptions that differ only in it compare equal.
    """

    base: RigidBody
    mount: tuple[float, float, float]
    links: tuple[Link, ...]
    task: Mapping = dataclasses.field(default_factory=dict, compare=False, repr=False)
    #: the arm's joints and frames when it comes from a URDF file (spacerobot.urdf), else None
    arm: "urdf.UrdfArm | None" = None
    #: several arms on the base (a robot file's ``[[arms]]``), in file order; empty for the
    #: single arm of ``mount``/``links``/``arm`` (then ``chains()`` describes it the same way)
    arms: tuple[Arm, ...] = ()

    def __post_init__(self):
        self.validate()

    def chains(self) -> tuple[Arm, ...]:
        """The arms on the base, each with its mount and link count: ``arms``, or the single
        arm (unnamed: no prefix) of ``mount``, ``links`` and ``arm``."""
        if self.arms:
            return self.arms
        return (Arm("", tuple(self.mount), IDENTITY, len(self.links), self.arm),)

    def arm_links(self) -> list[tuple[Arm, tuple[Link, ...], int]]:
        """``(arm, its links, index of its first link in links)`` for every arm."""
        out, first = [], 0
        for arm in self.chains():
            out.append((arm, self.links[first:first + arm.links], first))
            first += arm.links
        return out

    @property
    def n_joints(self) -> int:
        """Number of arm joints n (the model has 6 + n coordinates)."""
        return len(self.links)

    @property
    def total_mass(self) -> float:
        """Total mass of base and links (kg)."""
        return self.base.mass + sum(link.body.mass for link in self.links)

    def validate(self) -> None:
        """Raise ParameterError naming the first invalid field."""
        self.base.validate("base")
        _check_finite([f"base.mount_{a}" for a in "xyz"], self.mount)
        if not self.links:
            raise ParameterError("links: the robot needs at least one link")
        self._validate_arms()
        if self.arm is not None and len(self.arm.joints) != len(self.links):
            raise ParameterError(f"links: {len(self.links)} bodies for the "
                                 f"{len(self.arm.joints)} joints of {self.arm.path}")
        for i, link in enumerate(self.links, start=1):
            link.body.validate(f"link{i}")
            _check_finite([f"link{i}.com_{a}" for a in "xyz"], link.com)
            if link.dh is not None:
                link.dh.validate(f"link{i}")

    def _validate_arms(self) -> None:
        seen = set()
        for k, arm in enumerate(self.arms):
            where = f"arms[{k}] ({arm.name!r})"
            if not arm.name or not arm.name.replace("_", "a").isalnum() or not arm.name[0].isalpha():
                raise ParameterError(f"{where}.name: must be letters, digits and _, starting "
                                     "with a letter")
            if arm.name in seen:
                raise ParameterError(f"{where}.name: two arms named {arm.name!r}")
            seen.add(arm.name)
            if arm.links < 1:
                raise ParameterError(f"{where}: the arm has no moving joint")
            if arm.urdf is not None and len(arm.urdf.joints) != arm.links:
                raise ParameterError(f"{where}: {arm.links} bodies for the "
                                     f"{len(arm.urdf.joints)} joints of {arm.urdf.path}")
            _check_finite([f"{arm.name}.mount_{a}" for a in "xyz"], arm.mount)
            _check_rotation(arm.name, arm.rotation)
        self._validate_names()
        if self.arms and sum(a.links for a in self.arms) != len(self.links):
            raise ParameterError(f"arms: {sum(a.links for a in self.arms)} links in the arms, "
                                 f"{len(self.links)} in the robot")

    def _validate_names(self) -> None:
        """Joint names become FMI variable names (``q.<name>``) and CSV headers: each part
        between dots must be a plain identifier, and no two coordinates may share a name."""
        seen = {}
        for c in self.coordinates():
            if not all(_NAME.fullmatch(part) for part in c.name.split(".")):
                raise ParameterError(f"joint {c.name!r}: not a usable name (letters, digits and "
                                     "_, not starting with a digit; it becomes the FMU variable "
                                     f"q.{c.name})")
            if c.name in seen:
                what = "a base coordinate" if seen[c.name] < N_BASE else "another joint"
                raise ParameterError(f"joint {c.name!r}: same name as {what} (rename it or its "
                                     "arm)")
            seen[c.name] = len(seen)

    # -- names and sizes ---------------------------------------------------------------
    def coordinates(self) -> tuple[Coordinate, ...]:
        """Generalized coordinates, paper order: the base's six, then each arm's joints: joint i
        of a DH arm as ``th<i>``, a URDF arm's joints by their own names (in m for a prismatic
        joint); with several arms each name is prefixed by its arm's (``left.th1``)."""
        return BASE_COORDINATES + tuple(
            Coordinate(name, unit, f"joint {label} {'position' if unit == 'm' else 'angle'}")
            for name, unit, label in self._joint_names("th"))

    def channels(self) -> tuple[Coordinate, ...]:
        """Actuation (and disturbance) channels: base force, base torque, then per joint its
        torque (``tau<i>``; a URDF arm: the joint's name, a force in N for a prismatic joint;
        prefixed by the arm's name as the coordinates are)."""
        return BASE_CHANNELS + tuple(
            Coordinate(name, "N" if unit == "m" else "N.m",
                       f"joint {label} {'force' if unit == 'm' else 'torque'}")
            for name, unit, label in self._joint_names("tau"))

    def _joint_names(self, dh_stem: str) -> list[tuple[str, str, str]]:
        """``(name, unit of the coordinate, label in descriptions)`` of every arm joint, in
        coordinate order."""
        out = []
        for arm, links, _ in self.arm_links():
            prefix = f"{arm.name}." if arm.name else ""
            of = f" of the arm {arm.name}" if arm.name else ""
            if arm.urdf is not None:
                out += [(prefix + j.name, j.unit, j.name + of) for j in arm.urdf.joints]
            else:
                out += [(f"{prefix}{dh_stem}{i}", "rad", f"{i}{of}")
                        for i in range(1, len(links) + 1)]
        return out

    # -- named scalar parameters (used by the FMUs) -------------------------------------
    def parameters(self) -> list[Parameter]:
        """Every scalar parameter of the description, in FMU declaration order."""
        out = [dataclasses.replace(p, path=("base",) + p.path)
               for p in self.base.parameters("base", "base body frame")]
        if not self.arms:
            out += [Parameter(f"base.mount_{a}", "m",
                              f"Joint-1 mount point, {a} coordinate in the base body frame",
                              float(self.mount[k]), ("mount", k)) for k, a in enumerate("xyz")]
        for j, arm in enumerate(self.arms):
            out += [Parameter(f"{arm.name}.mount_{a}", "m",
                              f"Mount point of the arm {arm.name}, {a} coordinate in the base "
                              "body frame", float(arm.mount[k]), ("arms", j, "mount", k))
                    for k, a in enumerate("xyz")]
        for i, link in enumerate(self.links, start=1):
            frame = f"DH frame {i}" if link.dh is not None else f"frame of joint {i}"
            name, at = f"link{i}", ("links", i - 1)
            out += [dataclasses.replace(p, path=at + ("body",) + p.path)
                    for p in link.body.parameters(name, frame)]
            out += [Parameter(f"{name}.com_{a}", "m", f"CoM of the {name}, {a} coordinate in "
                              f"the {frame}", float(link.com[k]), at + ("com", k))
                    for k, a in enumerate("xyz")]
            for field, unit, meaning in (() if link.dh is None else
                                         (("alpha", "rad", "twist alpha"),
                                          ("l", "m", "length l (along x)"),
                                          ("d", "m", "offset d (along z)"))):
                out.append(Parameter(f"{name}.dh_{field}", unit, f"DH {meaning} of joint {i}",
                                     float(getattr(link.dh, field)), at + ("dh", field)))
        return out

    def to_parameters(self) -> dict[str, float]:
        """``{name: value}`` of every parameter, in declaration order."""
        return parameter_values(self.parameters())

    @classmethod
    def from_parameters(cls, values: Mapping[str, float],
                        template: "RobotDescription | None" = None) -> "RobotDescription":
        """Rebuild (and validate) a description from its parameters. The number of links is
        that of the ``link<i>.mass`` names given, which must be 1, 2, ... n without a gap;
        the rest (a URDF arm's joints) comes from ``template`` (default: ``nominal()``)."""
        n = sum(1 for k in values if k.startswith("link") and k.endswith(".mass"))
        if n == 0 or any(f"link{i}.mass" not in values for i in range(1, n + 1)):
            raise ParameterError(f"link<i>.mass: need link1 ... linkN without a gap, got "
                                 f"{sorted(k for k in values if k.endswith('.mass'))}")
        template = (template or nominal()).with_links(n)
        return apply(template, template.parameters(), values)

    def with_links(self, n: int) -> "RobotDescription":
        """The same base with ``n`` links: this robot's first n, the last one repeated (and,
        if n differs, no task: its per-coordinate values would not fit)."""
        if n == self.n_joints:
            return self
        if self.arm is not None or self.arms:
            what = f"the URDF arm {self.arm.path}" if self.arm is not None else "the arms"
            raise ParameterError(f"link<i>: {n} links given, {what} has {self.n_joints}")
        links = tuple(self.links[min(i, self.n_joints - 1)] for i in range(n))
        return dataclasses.replace(self, links=links, task={})

    def to_toml(self) -> str:
        """The description as a robot file (``load`` reads it back; no [task] section)."""
        def vec(v):
            return "[" + ", ".join(repr(float(x)) for x in v) + "]"

        if self.arm is not None or self.arms:
            raise ValueError("to_toml: a URDF or several-arm robot is written as its TOML file "
                             "(and URDF)")

        lines = ["[base]", f"mass = {self.base.mass!r}", f"inertia = {vec(self.base.inertia)}",
                 f"products = {vec(self.base.products)}", f"mount = {vec(self.mount)}"]
        for link in self.links:
            dh = link.dh
            lines += ["", "[[links]]", f"mass = {link.body.mass!r}",
                      f"inertia = {vec(link.body.inertia)}", f"products = {vec(link.body.products)}",
                      f"com = {vec(link.com)}",
                      f"dh = {{ alpha = {dh.alpha!r}, l = {dh.l!r}, d = {dh.d!r} }}"]
        return "\n".join(lines) + "\n"

    def replace_body(self, which: str, **changes) -> "RobotDescription":
        """Return a copy with the body ``"base"`` or ``"link<i>"`` changed (e.g. ``mass=90``)."""
        if which == "base":
            return dataclasses.replace(self, base=dataclasses.replace(self.base, **changes))
        i = int(which.removeprefix("link")) - 1
        links = list(self.links)
        links[i] = dataclasses.replace(links[i], body=dataclasses.replace(links[i].body, **changes))
        return dataclasses.replace(self, links=tuple(links))


#: The keys a robot file may hold (anything else is refused, not silently dropped).
FILE_SECTIONS = ("base", "links", "arm", "arms", "task")
ARM_KEYS = ("name", "mount", "rotation", "rpy", "urdf", "end_effector", "fixed_joints", "links")


def _number(table, key: str, where: str, default=None) -> float:
    """``table[key]`` as a float: a TOML integer or float, nothing else (no bool, no text)."""
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: must be a table")
    value = table.get(key, default)
    if value is None:
        raise ParameterError(f"{where}.{key}: missing")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where}.{key} = {value!r}: must be a number")
    return float(value)


def _vector(table, key: str, where: str, n: int = 3, default=None) -> tuple[float, ...]:
    """``table[key]`` as a tuple of n floats (a TOML array of n numbers)."""
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: must be a table")
    value = table.get(key, default)
    if value is None:
        raise ParameterError(f"{where}.{key}: missing")
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ParameterError(f"{where}.{key} = {value!r}: must be a list of {n} numbers")
    return tuple(_number({key: v}, key, where) for v in value)


BASE_KEYS = ("mass", "inertia", "products", "mount")
LINK_KEYS = ("mass", "inertia", "products", "com", "dh")


def _known_keys(table, allowed, where: str) -> None:
    """Raise ParameterError for a key of ``table`` not in ``allowed`` (a typo is not dropped)."""
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: must be a table")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ParameterError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(allowed)})")


def _body(table, where: str) -> RigidBody:
    """The mass properties of a ``[base]`` or ``[[links]]`` table."""
    _known_keys(table, BASE_KEYS if where == "base" else LINK_KEYS, where)
    return RigidBody(_number(table, "mass", where), _vector(table, "inertia", where),
                     _vector(table, "products", where, default=(0.0, 0.0, 0.0)))


def _urdf_links(section: dict, folder: Path, where: str):
    """(UrdfArm, links) of an arm section naming a URDF file (relative to the robot file)."""
    from .urdf import read_arm, resolve

    arm, bodies = read_arm(resolve(section["urdf"], folder), section.get("end_effector"),
                           tuple(section.get("fixed_joints", ())))
    links = []
    for joint, (m, com, i) in zip(arm.joints, bodies):
        body = RigidBody(float(m), (i[0, 0], i[1, 1], i[2, 2]), (i[0, 1], i[0, 2], i[1, 2]))
        body.validate(f"{arm.path}: <link> of joint {joint.name!r} ({where})")
        links.append(Link(body=body, com=tuple(map(float, com))))
    return arm, tuple(links)


def _dh_links(rows, where: str = "links") -> tuple[Link, ...]:
    """The links of DH rows (``[[links]]`` tables)."""
    if not isinstance(rows, list) or not rows:
        raise ParameterError(f"{where} = {rows!r}: must be one or more [[{where}]] tables")
    links = []
    for i, row in enumerate(rows):
        at = f"{where}[{i}]"
        if not isinstance(row, dict):
            raise ParameterError(f"{at}: must be a table")
        dh = row.get("dh")
        links.append(Link(body=_body(row, at), com=_vector(row, "com", at),
                          dh=DH(_number(dh, "alpha", f"{at}.dh"), _number(dh, "l", f"{at}.dh"),
                                _number(dh, "d", f"{at}.dh"))))
    return tuple(links)


def rpy_rotation(rpy) -> tuple:
    """Rotation matrix Rz(yaw) Ry(pitch) Rx(roll) of ``rpy = (roll, pitch, yaw)`` (rad), the
    URDF convention, as a 3x3 tuple."""
    r, p, y = map(float, rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    m = (np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
         @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))
    return tuple(tuple(float(v) for v in row) for row in m)


def _arm(section, k: int, folder: Path) -> tuple[Arm, tuple[Link, ...]]:
    """One ``[[arms]]`` table: its Arm and links."""
    if not isinstance(section, dict):
        raise ParameterError(f"arms[{k}]: must be a table")
    name = section.get("name")
    where = f"arms[{k}] ({name!r})" if name else f"arms[{k}]"
    _known_keys(section, ARM_KEYS, where)
    if not isinstance(name, str):
        raise ParameterError(f"{where}.name: missing (every arm needs a name)")
    if "rotation" in section and "rpy" in section:
        raise ParameterError(f"{where}: give rotation or rpy, not both")
    if ("urdf" in section) == ("links" in section):
        raise ParameterError(f"{where}: give either urdf = \"FILE\" or [[arms.links]] DH rows")
    if "rpy" in section:
        rotation = rpy_rotation(_vector(section, "rpy", where))
    else:
        rows = section.get("rotation", IDENTITY)
        if not isinstance(rows, (list, tuple)) or len(rows) != 3:
            raise ParameterError(f"{where}.rotation = {rows!r}: must be 3 rows of 3 numbers")
        rotation = tuple(_vector({"rotation": row}, "rotation", where) for row in rows)
    urdf = None
    if "urdf" in section:
        if not isinstance(section["urdf"], str):
            raise ParameterError(f"{where}.urdf = {section['urdf']!r}: must be a file name")
        urdf, links = _urdf_links(section, folder, where)
    else:
        links = _dh_links(section["links"], f"arms[{k}].links")
    mount = _vector(section, "mount", where, default=(0.0, 0.0, 0.0))
    return Arm(name, mount, rotation, len(links), urdf), links


def _from_urdf(path: Path) -> RobotDescription:
    """A URDF arm alone: the paper's base, the arm's root frame at the paper's mount point (on
    the base's top face), no [task] (default manoeuvre and gains)."""
    arm, links = _urdf_links({"urdf": path.name}, path.parent, path.name)
    paper = nominal()
    return RobotDescription(base=paper.base, mount=paper.mount, links=links, arm=arm)


def load(path: Path | str = NOMINAL_FILE) -> RobotDescription:
    """Load and validate a robot description (default: the paper's Tables 2 and 3).

    A robot file (TOML) has a ``[base]`` and either one arm: a list of DH ``[[links]]`` or an
    ``[arm]`` section naming a URDF file (``urdf``, relative to the robot file; optional
    ``end_effector`` frame and ``fixed_joints`` to lock), read with pinocchio's parser
    (``spacerobot.urdf``), mounted at ``base.mount``; or several ``[[arms]]``, each with a
    ``name``, its ``mount`` point and orientation (``rotation``, a 3x3 matrix, or ``rpy``) in
    the base frame and either ``urdf`` or DH ``[[arms.links]]``. A ``.urdf`` file alone is
    the arm on the paper's base (``_from_urdf``)."""
    path = Path(path)
    if path.suffix.lower() == ".urdf":
        if not path.is_file():
            raise ParameterError(f"{path}: no such URDF file")
        return _from_urdf(path)
    try:
        with open(path, "rb") as f:
            raw = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"{path}: not a readable robot file ({exc})") from None
    try:
        unknown = sorted(set(raw) - set(FILE_SECTIONS))
        if unknown:
            raise ParameterError(f"unknown section [{unknown[0]}] (allowed: "
                                 f"{', '.join(FILE_SECTIONS)})")
        base = _body(raw.get("base"), "base")
        task = raw.get("task", {})
        if "arms" in raw:
            if "arm" in raw or "links" in raw:
                raise ParameterError("[[arms]] and [arm] / [[links]]: give one arm or several, "
                                     "not both")
            if not isinstance(raw["arms"], list) or not raw["arms"]:
                raise ParameterError("arms: must be one or more [[arms]] tables")
            parts = [_arm(section, k, path.parent) for k, section in enumerate(raw["arms"])]
            return RobotDescription(base=base, mount=(0.0, 0.0, 0.0),
                                    links=tuple(l for _, links in parts for l in links),
                                    task=task, arms=tuple(a for a, _ in parts))
        arm = None
        if "arm" in raw:
            if "links" in raw:
                raise ParameterError("[arm] and [[links]]: give the arm as a URDF or as DH rows, "
                                     "not both")
            if not isinstance(raw["arm"], dict) or not isinstance(raw["arm"].get("urdf"), str):
                raise ParameterError("arm.urdf: missing (the URDF file of the arm)")
            arm, links = _urdf_links(raw["arm"], path.parent, "[arm]")
        elif "links" in raw:
            links = _dh_links(raw["links"])
        else:
            raise ParameterError("no arm: give [[links]] DH rows, an [arm] URDF or [[arms]]")
        return RobotDescription(base=base, mount=_vector(raw["base"], "mount", "base"),
                                links=links, task=task, arm=arm)
    except KeyError as exc:
        raise ParameterError(f"{path}: missing field {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{path}: {exc}") from None


def nominal() -> RobotDescription:
    """The paper's robot (Tables 2 and 3), as read from ``data/robot.toml`` at import."""
    return _NOMINAL


# Read once at import: an FMU's copy of this module stays cached under its unique name after
# the host deletes the FMU's extraction folder, so nothing may be read from disk later.
_NOMINAL = load(NOMINAL_FILE)


def parametric_change(desc: RobotDescription | None = None) -> RobotDescription:
    """The paper's parametric-change plant (Section 5): lighter base, heavier link 3."""
    desc = desc or nominal()
    desc = desc.replace_body("base", mass=90.0, inertia=(27.0, 27.0, 27.0))
    return desc.replace_body("link3", mass=11.0, inertia=(0.0088, 0.88, 0.88))
