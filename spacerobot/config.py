"""Configurations of the four blocks, and their named scalar parameters (declared once).

Each block's configuration is a frozen dataclass with a ``parameters()`` table
(``spacerobot.parameters``): the FMU variable names, units, descriptions and start values, and
``from_parameters`` to rebuild a validated configuration from flat values. The names are the
FMU parameter names and the names in the SSP parameter sets (.ssv), so the FMU wrappers, the
monolithic reference and the case files share one mapping.

Every name and size derives from the robot description (``RobotDescription.coordinates`` and
``channels``): a robot of n joints has 6 + n coordinates. The defaults of a block (manoeuvre,
gains, disturbance) come from the ``[task]`` section of the robot file (``data/robot.toml``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from . import robot as robot_mod
from .control import MODES, Gains, ReachingLaw, SlidingModeController
from .disturbance import DisturbanceProfile
from .fuzzy import LABELS as FUZZY_LABELS
from .fuzzy import FuzzyMap
from .parameters import Parameter, ParameterError, apply, prefixed, values
from .robot import Coordinate, RobotDescription

DEG = np.pi / 180.0


def per_coordinate(value, n: int, what: str) -> np.ndarray:
    """A task value as an array of n: a number for all, or a list of exactly n."""
    out = np.array(np.broadcast_to(np.asarray(value, dtype=float), (n,))
                   if np.ndim(value) == 0 else np.asarray(value, dtype=float))
    if out.shape != (n,):
        raise ParameterError(f"[task] {what}: need one number or {n} numbers, got {len(out)}")
    return out


def task_value(desc: RobotDescription, section: str, key: str, default, n: int | None = None):
    """``[task.<section>] key`` of the robot's file, as an array of n (default: 6 + joints),
    or ``default`` where the file has none."""
    n = len(desc.coordinates()) if n is None else n
    value = desc.task.get(section, {}).get(key)
    return per_coordinate(default if value is None else value, n, f"{section}.{key}")


def _default_q_end(desc: RobotDescription) -> np.ndarray:
    """Without a [task]: base held at the origin, every joint to 0.5 rad."""
    return np.concatenate((np.zeros(robot_mod.N_BASE), np.full(desc.n_joints, 0.5)))


# -- the names of the paper's robot, for the study and the docs -------------------------------
_NOMINAL = robot_mod.nominal()
COORDINATES = tuple(c.name for c in _NOMINAL.coordinates())
COORDINATE_UNITS = tuple(c.unit for c in _NOMINAL.coordinates())
COORDINATE_MEANING = tuple(c.meaning for c in _NOMINAL.coordinates())
CHANNELS = tuple(c.name for c in _NOMINAL.channels())
CHANNEL_UNITS = tuple(c.unit for c in _NOMINAL.channels())
CHANNEL_MEANING = tuple(c.meaning for c in _NOMINAL.channels())
#: Section 5 start and end of the manoeuvre (paper order, m and rad).
Q_START = task_value(_NOMINAL, "trajectory", "q_start", 0.0)
Q_END = task_value(_NOMINAL, "trajectory", "q_end", _default_q_end(_NOMINAL))


def vector_names(prefix: str, names=COORDINATES) -> list[str]:
    """``["prefix.x", "prefix.y", ...]``: scalar names of a vector over ``names``."""
    return [f"{prefix}.{n}" for n in names]


def vector_parameters(prefix: str, vector, names=COORDINATES) -> dict[str, float]:
    """``{"prefix.x": vector[0], ...}``: a vector as named scalars."""
    return dict(zip(vector_names(prefix, names), map(float, vector)))


def vector_table(prefix: str, vector, over: Sequence[Coordinate], unit, text,
                 path: tuple) -> list[Parameter]:
    """Parameters ``prefix.<coordinate>`` of one vector field; ``unit(c)`` and ``text(c)`` give
    each element's unit and description."""
    return [Parameter(f"{prefix}.{c.name}", unit(c), text(c), float(vector[i]), path + (i,))
            for i, c in enumerate(over)]


def _check_finite(values: Mapping[str, object]) -> None:
    for name, value in values.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise ParameterError(f"{name} = {value!r}: must be a finite number")


def _n_joints(values: Mapping[str, object], prefix: str) -> int:
    """Number of joints of a vector parameter family ``prefix.*`` (6 base entries + n)."""
    n = sum(1 for k in values if k.startswith(prefix + ".")) - robot_mod.N_BASE
    if n < 1:
        raise ParameterError(f"{prefix}.*: need the 6 base coordinates and >= 1 joint")
    return n


@dataclass(frozen=True)
class PlantConfig:
    """Plant: robot, initial state (paper order; m, rad, m/s, rad/s), internal RK4 step (s)."""

    robot: RobotDescription = field(default_factory=robot_mod.nominal)
    q0: np.ndarray = None
    qd0: np.ndarray = None
    max_step: float = 1e-3

    #: Range of the internal step (s): below 1 us a 1 s step already costs 1e6 substeps.
    MAX_STEP_RANGE = (1e-6, 1.0)

    def __post_init__(self):
        n = len(self.robot.coordinates())
        if self.q0 is None:
            object.__setattr__(self, "q0", task_value(self.robot, "trajectory", "q_start", 0.0))
        if self.qd0 is None:
            object.__setattr__(self, "qd0", np.zeros(n))
        lo, hi = self.MAX_STEP_RANGE
        if not lo <= self.max_step <= hi:
            raise ParameterError(f"max_step = {self.max_step!r}: must be in [{lo:g}, {hi:g}] s")
        for name, v in (("q0", self.q0), ("qd0", self.qd0)):
            if np.shape(v) != (n,):
                raise ParameterError(f"{name}: need {n} values, got {np.shape(v)}")

    def parameters(self) -> list[Parameter]:
        """Every plant parameter: the robot's, then q0.*, qd0.*, max_step."""
        coords = self.robot.coordinates()
        out = [dataclasses.replace(p, path=("robot",) + p.path) for p in self.robot.parameters()]
        out += vector_table("q0", self.q0, coords, lambda c: c.unit,
                            lambda c: f"Initial {c.meaning}", ("q0",))
        out += vector_table("qd0", self.qd0, coords, lambda c: c.unit + "/s",
                            lambda c: f"Initial rate of {c.meaning}", ("qd0",))
        out.append(Parameter("max_step", "s", "Largest internal RK4 step of the plant",
                             float(self.max_step), ("max_step",)))
        return out

    def to_parameters(self) -> dict[str, float]:
        """Flat ``{name: value}`` of every plant parameter."""
        return values(self.parameters())

    @classmethod
    def from_parameters(cls, v: Mapping[str, float], robot: RobotDescription | None = None
                        ) -> "PlantConfig":
        """Rebuild and validate; raises ParameterError naming the bad parameter. ``robot``:
        the robot the names belong to (default: the one the FMUs are built for)."""
        _check_finite(v)
        template = cls(robot=(robot or robot_mod.nominal()).with_links(_n_joints(v, "q0")))
        return apply(template, template.parameters(), v)


@dataclass(frozen=True)
class TrajectoryConfig:
    """Quintic manoeuvre: start and end (paper order), start and end time (s)."""

    q_start: np.ndarray = None
    q_end: np.ndarray = None
    t0: float = None
    tf: float = None
    #: the robot whose coordinates these are (names, units and [task] defaults)
    robot: RobotDescription = field(default_factory=robot_mod.nominal, compare=False)

    def __post_init__(self):
        task = self.robot.task.get("trajectory", {})
        for key, default in (("t0", 0.0), ("tf", 20.0)):
            if getattr(self, key) is None:
                object.__setattr__(self, key, float(task.get(key, default)))
        if self.q_start is None:
            object.__setattr__(self, "q_start",
                               task_value(self.robot, "trajectory", "q_start", 0.0))
        if self.q_end is None:
            object.__setattr__(self, "q_end", task_value(self.robot, "trajectory", "q_end",
                                                         _default_q_end(self.robot)))
        if not self.tf > self.t0:
            raise ParameterError(f"tf = {self.tf!r}: must be > t0 = {self.t0!r}")

    def parameters(self) -> list[Parameter]:
        """q_start.*, q_end.*, t0, tf."""
        coords = self.robot.coordinates()
        out = vector_table("q_start", self.q_start, coords, lambda c: c.unit,
                           lambda c: f"Start of the manoeuvre: {c.meaning}", ("q_start",))
        out += vector_table("q_end", self.q_end, coords, lambda c: c.unit,
                            lambda c: f"End of the manoeuvre: {c.meaning}", ("q_end",))
        out += [Parameter("t0", "s", "Start time of the manoeuvre", float(self.t0), ("t0",)),
                Parameter("tf", "s", "End time of the manoeuvre", float(self.tf), ("tf",))]
        return out

    def to_parameters(self) -> dict[str, float]:
        """Flat ``{name: value}`` of every trajectory parameter."""
        return values(self.parameters())

    @classmethod
    def from_parameters(cls, v: Mapping[str, float], robot: RobotDescription | None = None
                        ) -> "TrajectoryConfig":
        """Rebuild and validate; raises ParameterError naming the bad parameter."""
        _check_finite(v)
        template = cls(robot=(robot or robot_mod.nominal()).with_links(_n_joints(v, "q_start")))
        return apply(template, template.parameters(), v)


def default_gains(desc: RobotDescription) -> Gains:
    """The robot's gains ([task.controller]; default: the paper's 3, 1.5, 2, 0.1)."""
    return Gains(*(task_value(desc, "controller", key, default)
                   for key, default in (("Kp", 3.0), ("Ki", 1.5), ("Ks", 2.0), ("G", 0.1))))


@dataclass(frozen=True)
class ControllerConfig:
    """Controller: mode (``spacerobot.control.MODES``), gains, fuzzy map, the parameters of the
    reaching laws beyond the paper, its own nominal robot model."""

    mode: str = "FSMC"
    gains: Gains = None
    fuzzy: FuzzyMap = field(default_factory=FuzzyMap)
    model: RobotDescription = field(default_factory=robot_mod.nominal)
    reaching: ReachingLaw = field(default_factory=ReachingLaw)

    #: gain field -> (FMU name, unit, description)
    GAINS = {"kp": ("Kp", "1/s", "Sliding-surface gain Kp,"), "ki": ("Ki", "1/s2", "Integral gain Ki,"),
             "ks": ("Ks", "1/s", "Proportional reaching gain Ks,"),
             "g": ("G", "1/s2", "Switching gain G,")}

    def __post_init__(self):
        names = [c.name for c in self.model.coordinates()]
        object.__setattr__(self, "gains", default_gains(self.model) if self.gains is None
                           else self.gains.resized(len(names)))
        if self.mode not in MODES:
            raise ParameterError(f"mode = {self.mode!r}: must be one of {', '.join(MODES)}")
        self.gains.validate({key: [f"{label}.{c}" for c in names]
                             for key, (label, _, _) in self.GAINS.items()})
        try:
            self.reaching.validate()
        except ValueError as exc:
            raise ParameterError(str(exc)) from None

    def law(self) -> SlidingModeController:
        """The control law of this configuration, with its own nominal model."""
        from .dynamics import RobotDynamics

        return SlidingModeController(RobotDynamics(self.model), self.gains, self.mode,
                                     self.fuzzy, self.reaching)

    def parameters(self) -> list[Parameter]:
        """mode, Kp.*, Ki.*, Ks.*, G.*, fuzzy.*, model.* (the controller's own robot)."""
        coords = self.model.coordinates()
        out = [Parameter("mode", "", "Reaching law: FSMC (the paper's fuzzy map), SMC (sign), "
                         "BLSMC (boundary layer), NFSMC (nonlinear fuzzy map), STSMC "
                         "(super-twisting) or FREE (free-floating: base thrusters off)",
                         self.mode, ("mode",))]
        for key, (label, unit, text) in self.GAINS.items():
            out += vector_table(label, getattr(self.gains, key), coords, lambda c, u=unit: u,
                                lambda c, t=text: f"{t} {c.meaning}", ("gains", key))
        out += [Parameter("fuzzy.input_range", "1/s",
                          "Fuzzy input range: outer set centres at +-range",
                          float(self.fuzzy.input_range), ("fuzzy", "input_range")),
                Parameter("fuzzy.width", "1/s", "Half-base width beta of the triangular input sets",
                          float(self.fuzzy.width), ("fuzzy", "width")),
                Parameter("fuzzy.output_range", "1",
                          "Fuzzy output range: outer singletons at +-range",
                          float(self.fuzzy.output_range), ("fuzzy", "output_range"))]
        r = self.reaching
        out.append(Parameter("boundary_layer", "1/s", "BLSMC: boundary-layer width phi of "
                             "sat(s / phi)", float(r.boundary_layer), ("reaching", "boundary_layer")))
        out += [Parameter(f"nonlinear_fuzzy.{label}", "1", f"NFSMC: output singleton {label} of "
                          "the nonlinear fuzzy map", float(c), ("reaching", "singletons", k))
                for k, (label, c) in enumerate(zip(FUZZY_LABELS, r.singletons))]
        out += [Parameter("supertwisting.lambda", "1", "STSMC: gain lambda of |s|^(1/2) sgn(s)",
                          float(r.st_lambda), ("reaching", "st_lambda")),
                Parameter("supertwisting.alpha", "1/s", "STSMC: gain alpha of dv/dt = alpha sgn(s)",
                          float(r.st_alpha), ("reaching", "st_alpha"))]
        out += prefixed(self.model.parameters(), "model.", ("model",),
                        "Controller nominal model: ")
        return out

    def to_parameters(self) -> dict[str, float | str]:
        """Flat ``{name: value}`` of every controller parameter (``mode`` is a string)."""
        return values(self.parameters())

    @classmethod
    def from_parameters(cls, v: Mapping[str, float | str], robot: RobotDescription | None = None
                        ) -> "ControllerConfig":
        """Rebuild and validate; raises ParameterError naming the bad parameter."""
        _check_finite(v)
        model = {k[len("model."):]: val for k, val in v.items() if k.startswith("model.")}
        try:  # the robot names its own fields (base.mass); here they are model.base.mass
            template = cls(model=RobotDescription.from_parameters(model, robot) if model
                           else (robot or robot_mod.nominal()).with_links(_n_joints(v, "Kp")))
        except ParameterError as exc:
            raise ParameterError(f"model.{exc}") from None
        return apply(template, template.parameters(), v)


@dataclass(frozen=True)
class DisturbanceConfig:
    """Disturbance: the profile over the channels of a robot (names and units from it)."""

    profile: DisturbanceProfile = None
    robot: RobotDescription = field(default_factory=robot_mod.nominal, compare=False)

    def __post_init__(self):
        if self.profile is None:
            task = self.robot.task.get("disturbance", {})
            object.__setattr__(self, "profile", DisturbanceProfile(
                *(tuple(task_value(self.robot, "disturbance", key, 0.0))
                  for key in ("amplitude", "omega", "phase")),
                gain=float(task.get("gain", -1.0))))

    def parameters(self) -> list[Parameter]:
        """enabled, gain, amplitude.*, omega.*, phase.*."""
        p, channels = self.profile, self.robot.channels()
        out = [Parameter("enabled", "", "Disturbance switch: false gives zero outputs",
                         bool(p.enabled), ("profile", "enabled")),
               Parameter("gain", "1",
                         "Sign/gain on the profile: -1 is Eq. 19 (tau_d on the left-hand side)",
                         float(p.gain), ("profile", "gain"))]
        units = {"amplitude": lambda c: c.unit, "omega": lambda c: "rad/s",
                 "phase": lambda c: "rad"}
        for key, unit in units.items():
            out += vector_table(key, getattr(p, key), channels, unit,
                                lambda c, k=key: f"Disturbance {k} of the {c.meaning}",
                                ("profile", key))
        return out

    def to_parameters(self) -> dict[str, float | bool]:
        """Flat ``{name: value}`` of every disturbance parameter."""
        return values(self.parameters())

    @classmethod
    def from_parameters(cls, v: Mapping[str, float | bool], robot: RobotDescription | None = None
                        ) -> "DisturbanceConfig":
        """Rebuild and validate; raises ParameterError naming the bad parameter."""
        _check_finite(v)
        template = cls(robot=(robot or robot_mod.nominal()).with_links(_n_joints(v, "amplitude")))
        return apply(template, template.parameters(), v)
