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

    def __post_init__(self):
        self.validate()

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
        if self.arm is not None and len(self.arm.joints) != len(self.links):
            raise ParameterError(f"links: {len(self.links)} bodies for the "
                                 f"{len(self.arm.joints)} joints of {self.arm.path}")
        for i, link in enumerate(self.links, start=1):
            link.body.validate(f"link{i}")
            _check_finite([f"link{i}.com_{a}" for a in "xyz"], link.com)
            if link.dh is not None:
                link.dh.validate(f"link{i}")

    # -- names and sizes ---------------------------------------------------------------
    def coordinates(self) -> tuple[Coordinate, ...]:
        """Generalized coordinates, paper order: the base's six, then joint i as ``th<i>``
        (a URDF arm: the joints' own names, in m for a prismatic joint)."""
        if self.arm is not None:
            return BASE_COORDINATES + tuple(
                Coordinate(j.name, j.unit, f"joint {j.name} {'position' if j.unit == 'm' else 'angle'}")
                for j in self.arm.joints)
        return BASE_COORDINATES + tuple(
            Coordinate(f"th{i}", "rad", f"joint {i} angle") for i in range(1, self.n_joints + 1))

    def channels(self) -> tuple[Coordinate, ...]:
        """Actuation (and disturbance) channels: base force, base torque, joint i torque
        (``tau<i>``; a URDF arm: the joint's name, a force in N for a prismatic joint)."""
        if self.arm is not None:
            return BASE_CHANNELS + tuple(
                Coordinate(j.name, "N" if j.unit == "m" else "N.m",
                           f"joint {j.name} {'force' if j.unit == 'm' else 'torque'}")
                for j in self.arm.joints)
        return BASE_CHANNELS + tuple(
            Coordinate(f"tau{i}", "N.m", f"joint {i} torque") for i in range(1, self.n_joints + 1))

    # -- named scalar parameters (used by the FMUs) -------------------------------------
    def parameters(self) -> list[Parameter]:
        """Every scalar parameter of the description, in FMU declaration order."""
        out = [dataclasses.replace(p, path=("base",) + p.path)
               for p in self.base.parameters("base", "base body frame")]
        out += [Parameter(f"base.mount_{a}", "m",
                          f"Joint-1 mount point, {a} coordinate in the base body frame",
                          float(self.mount[k]), ("mount", k)) for k, a in enumerate("xyz")]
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
        if self.arm is not None:
            raise ParameterError(f"link<i>: {n} links given, the URDF arm {self.arm.path} has "
                                 f"{self.n_joints}")
        links = tuple(self.links[min(i, self.n_joints - 1)] for i in range(n))
        return dataclasses.replace(self, links=links, task={})

    def to_toml(self) -> str:
        """The description as a robot file (``load`` reads it back; no [task] section)."""
        def vec(v):
            return "[" + ", ".join(repr(float(x)) for x in v) + "]"

        if self.arm is not None:
            raise ValueError("to_toml: a URDF robot is written as its TOML file and URDF")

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


def _urdf_links(raw: dict, folder: Path):
    """(UrdfArm, links) of the ``[arm]`` section: the URDF file relative to the robot file."""
    from .urdf import read_arm

    section = raw["arm"]
    arm, bodies = read_arm(folder / section["urdf"], section.get("end_effector"),
                           tuple(section.get("fixed_joints", ())))
    links = tuple(Link(body=RigidBody(m, (i[0, 0], i[1, 1], i[2, 2]), (i[0, 1], i[0, 2], i[1, 2])),
                       com=tuple(map(float, com))) for m, com, i in bodies)
    return arm, links


def load(path: Path | str = NOMINAL_FILE) -> RobotDescription:
    """Load and validate a robot description TOML file (default: the paper's Tables 2 and 3).

    The arm is either a list of DH ``[[links]]`` or an ``[arm]`` section naming a URDF file
    (``urdf``, relative to the robot file; optional ``end_effector`` frame and
    ``fixed_joints`` to lock), read with pinocchio's parser (``spacerobot.urdf``)."""
    try:
        with open(path, "rb") as f:
            raw = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"{path}: not a readable robot file ({exc})") from None
    try:
        base = RigidBody(float(raw["base"]["mass"]), tuple(map(float, raw["base"]["inertia"])),
                         tuple(map(float, raw["base"].get("products", (0, 0, 0)))))
        arm = None
        if "arm" in raw:
            arm, links = _urdf_links(raw, Path(path).parent)
        else:
            links = tuple(
                Link(body=RigidBody(float(l["mass"]), tuple(map(float, l["inertia"])),
                                    tuple(map(float, l.get("products", (0, 0, 0))))),
                     com=tuple(map(float, l["com"])),
                     dh=DH(float(l["dh"]["alpha"]), float(l["dh"]["l"]), float(l["dh"]["d"])))
                for l in raw["links"])
        return RobotDescription(base=base, mount=tuple(map(float, raw["base"]["mount"])),
                                links=links, task=raw.get("task", {}), arm=arm)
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
