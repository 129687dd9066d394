"""Configurations of the four blocks, flattened to and rebuilt from named scalar parameters.

The names here are the FMU parameter names and the names in the SSP parameter sets (.ssv), so
the FMU wrappers, the monolithic reference and the case files share one mapping. Units and
descriptions of every name: ``describe``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from . import robot as robot_mod
from .control import MODES, Gains
from .disturbance import DisturbanceProfile
from .fuzzy import FuzzyMap
from .robot import RobotDescription

#: Generalized coordinates in paper order, with units and meaning.
COORDINATES = ("x", "y", "z", "phi", "theta", "psi", "th1", "th2", "th3")
COORDINATE_UNITS = ("m",) * 3 + ("rad",) * 6
COORDINATE_MEANING = (
    "base CoM x (inertial)", "base CoM y (inertial)", "base CoM z (inertial)",
    "base roll phi", "base pitch theta", "base yaw psi",
    "joint 1 angle", "joint 2 angle", "joint 3 angle")

#: Physical actuation / disturbance channels, with units and meaning.
CHANNELS = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z",
            "tau1", "tau2", "tau3")
CHANNEL_UNITS = ("N",) * 3 + ("N.m",) * 6
CHANNEL_MEANING = (
    "base force x (inertial frame)", "base force y (inertial frame)",
    "base force z (inertial frame)", "base torque x about the base CoM (body frame)",
    "base torque y about the base CoM (body frame)",
    "base torque z about the base CoM (body frame)",
    "joint 1 torque", "joint 2 torque", "joint 3 torque")

DEG = np.pi / 180.0
#: Section 5 start and end of the manoeuvre (paper order, m and rad).
Q_START = np.array([0.11, 0.2, -0.3, 5 * DEG, 20 * DEG, 10 * DEG, 10 * DEG, 10 * DEG, 10 * DEG])
Q_END = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 40 * DEG, 60 * DEG, -30 * DEG])


def vector_names(prefix: str, names=COORDINATES) -> list[str]:
    """``["prefix.x", "prefix.y", ...]``: scalar names of a 9-vector."""
    return [f"{prefix}.{n}" for n in names]


def _vector(values: Mapping[str, float], prefix: str, names=COORDINATES) -> np.ndarray:
    return np.array([float(values[k]) for k in vector_names(prefix, names)])


def vector_parameters(prefix: str, vector, names=COORDINATES) -> dict[str, float]:
    """``{"prefix.x": vector[0], ...}``: a 9-vector as named scalars."""
    return dict(zip(vector_names(prefix, names), map(float, vector)))


def _check_finite(values: Mapping[str, float]) -> None:
    for name, value in values.items():
        if isinstance(value, float) and not np.isfinite(value):
            raise ValueError(f"{name} = {value!r}: must be a finite number")


@dataclass(frozen=True)
class PlantConfig:
    """Plant: robot, initial state (paper order; m, rad, m/s, rad/s), internal RK4 step (s)."""

    robot: RobotDescription = field(default_factory=robot_mod.nominal)
    q0: np.ndarray = field(default_factory=lambda: Q_START.copy())
    qd0: np.ndarray = field(default_factory=lambda: np.zeros(9))
    max_step: float = 1e-3

    def to_parameters(self) -> dict[str, float]:
        """Flat ``{name: value}`` of every plant parameter."""
        out = self.robot.to_parameters()
        out.update(vector_parameters("q0", self.q0))
        out.update(vector_parameters("qd0", self.qd0))
        out["max_step"] = float(self.max_step)
        return out

    @classmethod
    def from_parameters(cls, v: Mapping[str, float]) -> "PlantConfig":
        """Rebuild and validate; raises ValueError naming the bad parameter."""
        _check_finite(v)
        if not v["max_step"] > 0:
            raise ValueError(f"max_step = {v['max_step']!r}: must be > 0 s")
        return cls(robot=RobotDescription.from_parameters(v), q0=_vector(v, "q0"),
                   qd0=_vector(v, "qd0"), max_step=float(v["max_step"]))


@dataclass(frozen=True)
class TrajectoryConfig:
    """Quintic manoeuvre: start and end (paper order), start and end time (s)."""

    q_start: np.ndarray = field(default_factory=lambda: Q_START.copy())
    q_end: np.ndarray = field(default_factory=lambda: Q_END.copy())
    t0: float = 0.0
    tf: float = 20.0

    def to_parameters(self) -> dict[str, float]:
        """Flat ``{name: value}`` of every trajectory parameter."""
        out = vector_parameters("q_start", self.q_start)
        out.update(vector_parameters("q_end", self.q_end))
        out.update(t0=float(self.t0), tf=float(self.tf))
        return out

    @classmethod
    def from_parameters(cls, v: Mapping[str, float]) -> "TrajectoryConfig":
        """Rebuild and validate; raises ValueError naming the bad parameter."""
        _check_finite(v)
        if not v["tf"] > v["t0"]:
            raise ValueError(f"tf = {v['tf']!r}: must be > t0 = {v['t0']!r}")
        return cls(_vector(v, "q_start"), _vector(v, "q_end"), float(v["t0"]), float(v["tf"]))


@dataclass(frozen=True)
class ControllerConfig:
    """Controller: mode (FSMC or SMC), gains, fuzzy map, its own nominal robot model."""

    mode: str = "FSMC"
    gains: Gains = field(default_factory=Gains)
    fuzzy: FuzzyMap = field(default_factory=FuzzyMap)
    model: RobotDescription = field(default_factory=robot_mod.nominal)

    def to_parameters(self) -> dict[str, float | str]:
        """Flat ``{name: value}`` of every controller parameter (``mode`` is a string)."""
        out: dict[str, float | str] = {"mode": self.mode}
        for key, label in (("kp", "Kp"), ("ki", "Ki"), ("ks", "Ks"), ("g", "G")):
            out.update(vector_parameters(label, getattr(self.gains, key)))
        out.update({"fuzzy.input_range": float(self.fuzzy.input_range),
                    "fuzzy.width": float(self.fuzzy.width),
                    "fuzzy.output_range": float(self.fuzzy.output_range)})
        out.update({f"model.{k}": val for k, val in self.model.to_parameters().items()})
        return out

    @classmethod
    def from_parameters(cls, v: Mapping[str, float | str]) -> "ControllerConfig":
        """Rebuild and validate; raises ValueError naming the bad parameter."""
        _check_finite(v)
        if v["mode"] not in MODES:
            raise ValueError(f"mode = {v['mode']!r}: must be one of {', '.join(MODES)}")
        gains = Gains(*(_vector(v, label) for label in ("Kp", "Ki", "Ks", "G")))
        try:
            gains.validate()
        except ValueError as exc:  # name the FMU variable, not the array slot
            key, rest = str(exc).split("[", 1)
            index, rest = rest.split("]", 1)
            label = {"kp": "Kp", "ki": "Ki", "ks": "Ks", "g": "G"}[key]
            raise ValueError(f"{label}.{COORDINATES[int(index)]}{rest}") from None
        fuzzy = FuzzyMap(float(v["fuzzy.input_range"]), float(v["fuzzy.width"]),
                         float(v["fuzzy.output_range"]))
        try:
            model = RobotDescription.from_parameters(
                {k[len("model."):]: val for k, val in v.items() if k.startswith("model.")})
        except robot_mod.ParameterError as exc:
            raise robot_mod.ParameterError(f"model.{exc}") from None
        return cls(mode=str(v["mode"]), gains=gains, fuzzy=fuzzy, model=model)


def disturbance_parameters(profile: DisturbanceProfile) -> dict[str, float | bool]:
    """Flat ``{name: value}`` of a disturbance profile."""
    out: dict[str, float | bool] = {"enabled": bool(profile.enabled), "gain": float(profile.gain)}
    for key in ("amplitude", "omega", "phase"):
        out.update(vector_parameters(key, getattr(profile, key), CHANNELS))
    return out


def disturbance_from_parameters(v: Mapping[str, float | bool]) -> DisturbanceProfile:
    """Rebuild a disturbance profile; raises ValueError naming a non-finite parameter."""
    _check_finite(v)
    return DisturbanceProfile(
        **{key: tuple(_vector(v, key, CHANNELS)) for key in ("amplitude", "omega", "phase")},
        gain=float(v["gain"]), enabled=bool(v["enabled"]))


def describe(name: str) -> tuple[str, str]:
    """Return ``(unit, description)`` of any parameter name above ("" unit if dimensionless)."""
    head, _, tail = name.partition(".")
    if head in ("base", "link1", "link2", "link3"):
        return robot_mod.parameter_doc(name)
    if head == "model":
        unit, text = robot_mod.parameter_doc(tail)
        return unit, f"Controller nominal model: {text}"
    if tail in COORDINATES:
        i = COORDINATES.index(tail)
        unit = COORDINATE_UNITS[i]
        meaning = COORDINATE_MEANING[i]
        texts = {"q0": ("", "Initial"), "qd0": ("/s", "Initial rate of"),
                 "q_start": ("", "Start of the manoeuvre:"), "q_end": ("", "End of the manoeuvre:"),
                 "Kp": ("1/s", "Sliding-surface gain Kp,"), "Ki": ("1/s2", "Integral gain Ki,"),
                 "Ks": ("1/s", "Proportional reaching gain Ks,"),
                 "G": ("1/s2", "Switching gain G,")}
        suffix, text = texts[head]
        if head in ("Kp", "Ki", "Ks", "G"):
            return suffix, f"{text} {meaning}"
        return unit + suffix, f"{text} {meaning}"
    if tail in CHANNELS:
        i = CHANNELS.index(tail)
        units = {"amplitude": CHANNEL_UNITS[i], "omega": "rad/s", "phase": "rad"}
        return units[head], f"Disturbance {head} of the {CHANNEL_MEANING[i]}"
    fixed = {
        "max_step": ("s", "Largest internal RK4 step of the plant"),
        "t0": ("s", "Start time of the manoeuvre"), "tf": ("s", "End time of the manoeuvre"),
        "mode": ("", "Switching law: FSMC (fuzzy) or SMC (sign)"),
        "fuzzy.input_range": ("1/s", "Fuzzy input range: outer set centres at +-range"),
        "fuzzy.width": ("1/s", "Half-base width beta of the triangular input sets"),
        "fuzzy.output_range": ("1", "Fuzzy output range: outer singletons at +-range"),
        "enabled": ("", "Disturbance switch: false gives zero outputs"),
        "gain": ("1", "Sign/gain on the profile: -1 is Eq. 19 (tau_d on the left-hand side)"),
    }
    return fixed[name]
