"""The robot description: masses, inertias and geometry of the base and the three links.

One source of truth for the plant, the controller's nominal model, the tests and the docs.
The nominal values (Tables 2 and 3 of the paper) live in ``data/robot.toml``; frames and the
choices the paper leaves open are fixed in ``docs/conventions.md``.

A description can be flattened to named scalar parameters (``base.mass``, ``link2.Iyy``,
``link1.dh_alpha`` ...) and rebuilt from them: that is how the FMUs expose it.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

NOMINAL_FILE = Path(__file__).with_name("data") / "robot.toml"


class ParameterError(ValueError):
    """A robot parameter is invalid; the message names the field, its value and the rule."""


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
    """One arm link: its mass properties (in DH frame i), CoM position in DH frame i (m), DH row."""

    body: RigidBody
    com: tuple[float, float, float]
    dh: DH


@dataclass(frozen=True)
class RobotDescription:
    """The whole robot: base body, joint-1 mount point in the base frame (m), links 1..n."""

    base: RigidBody
    mount: tuple[float, float, float]
    links: tuple[Link, ...]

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
        for i, link in enumerate(self.links, start=1):
            link.body.validate(f"link{i}")
            _check_finite([f"link{i}.com_{a}" for a in "xyz"], link.com)
            link.dh.validate(f"link{i}")

    # -- flattening to named scalar parameters (used by the FMUs) --------------------------
    def to_parameters(self) -> dict[str, float]:
        """Return the description as ordered ``{name: value}`` scalars (see PARAMETER_DOCS)."""
        out: dict[str, float] = {}
        _body_to(out, "base", self.base)
        out.update(zip(("base.mount_x", "base.mount_y", "base.mount_z"), map(float, self.mount)))
        for i, link in enumerate(self.links, start=1):
            p = f"link{i}"
            _body_to(out, p, link.body)
            out.update(zip((f"{p}.com_x", f"{p}.com_y", f"{p}.com_z"), map(float, link.com)))
            out[f"{p}.dh_alpha"] = float(link.dh.alpha)
            out[f"{p}.dh_l"] = float(link.dh.l)
            out[f"{p}.dh_d"] = float(link.dh.d)
        return out

    @classmethod
    def from_parameters(cls, values: Mapping[str, float], n_joints: int = 3) -> "RobotDescription":
        """Rebuild (and validate) a description from ``to_parameters`` names."""
        v = values

        def body(p):
            return RigidBody(
                mass=float(v[f"{p}.mass"]),
                inertia=(float(v[f"{p}.Ixx"]), float(v[f"{p}.Iyy"]), float(v[f"{p}.Izz"])),
                products=(float(v[f"{p}.Ixy"]), float(v[f"{p}.Ixz"]), float(v[f"{p}.Iyz"])))

        links = tuple(
            Link(body=body(f"link{i}"),
                 com=(float(v[f"link{i}.com_x"]), float(v[f"link{i}.com_y"]),
                      float(v[f"link{i}.com_z"])),
                 dh=DH(float(v[f"link{i}.dh_alpha"]), float(v[f"link{i}.dh_l"]),
                       float(v[f"link{i}.dh_d"])))
            for i in range(1, n_joints + 1))
        mount = (float(v["base.mount_x"]), float(v["base.mount_y"]), float(v["base.mount_z"]))
        return cls(base=body("base"), mount=mount, links=links)

    def replace_body(self, which: str, **changes) -> "RobotDescription":
        """Return a copy with the body ``"base"`` or ``"link<i>"`` changed (e.g. ``mass=90``)."""
        if which == "base":
            return dataclasses.replace(self, base=dataclasses.replace(self.base, **changes))
        i = int(which.removeprefix("link")) - 1
        links = list(self.links)
        links[i] = dataclasses.replace(links[i], body=dataclasses.replace(links[i].body, **changes))
        return dataclasses.replace(self, links=tuple(links))


def _body_to(out: dict, prefix: str, body: RigidBody) -> None:
    out[f"{prefix}.mass"] = float(body.mass)
    for key, value in zip(("Ixx", "Iyy", "Izz"), body.inertia):
        out[f"{prefix}.{key}"] = float(value)
    for key, value in zip(("Ixy", "Ixz", "Iyz"), body.products):
        out[f"{prefix}.{key}"] = float(value)


def parameter_doc(name: str) -> tuple[str, str]:
    """Return ``(unit, description)`` of a ``to_parameters`` name, for FMU variables and docs."""
    body, field = name.split(".")
    frame = "base body frame" if body == "base" else f"DH frame {body[4:]}"
    if field == "mass":
        return "kg", f"Mass of the {body}"
    if field in ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"):
        return "kg.m2", f"{field} of the {body} about its CoM, in the {frame}"
    if field.startswith("mount_"):
        return "m", f"Joint-1 mount point, {field[-1]} coordinate in the base body frame"
    if field.startswith("com_"):
        return "m", f"CoM of the {body}, {field[-1]} coordinate in the {frame}"
    unit = "rad" if field == "dh_alpha" else "m"
    meaning = {"dh_alpha": "twist alpha", "dh_l": "length l (along x)", "dh_d": "offset d (along z)"}
    return unit, f"DH {meaning[field]} of joint {body[4:]}"


def load(path: Path | str = NOMINAL_FILE) -> RobotDescription:
    """Load and validate a robot description TOML file (default: the paper's Tables 2 and 3)."""
    with open(path, "rb") as f:
        raw = tomllib.load(f)
    try:
        base = RigidBody(float(raw["base"]["mass"]), tuple(map(float, raw["base"]["inertia"])),
                         tuple(map(float, raw["base"].get("products", (0, 0, 0)))))
        links = tuple(
            Link(body=RigidBody(float(l["mass"]), tuple(map(float, l["inertia"])),
                                tuple(map(float, l.get("products", (0, 0, 0))))),
                 com=tuple(map(float, l["com"])),
                 dh=DH(float(l["dh"]["alpha"]), float(l["dh"]["l"]), float(l["dh"]["d"])))
            for l in raw["links"])
        return RobotDescription(base=base, mount=tuple(map(float, raw["base"]["mount"])),
                                links=links)
    except KeyError as exc:
        raise ParameterError(f"{path}: missing field {exc}") from None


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
