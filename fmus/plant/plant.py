"""Plant FMU: the free-flying space robot (equations: fmus/plant/README.md, spacerobot.dynamics).

Inputs: physical actuation u and disturbance d (the same 6 + n channels, added). Outputs: q,
qd, per arm the end effector's position, orientation and velocity (END_EFFECTOR), and diagnostics (linear momentum, angular momentum about the system
CoM, kinetic energy). Integrates internally with RK4 (spacerobot.integrator). The robot (and so
n) is the one this FMU was built for (``spacerobot.robot.nominal``).
"""
import numpy as np
from pythonfmu import Fmi2Causality as C
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from fmus.common.slave import ArraySlave, StepError
from spacerobot import config as cfg
from spacerobot.dynamics import RobotDynamics
from spacerobot.integrator import (PlantDomain, SimulationError, check_state, integrate,
                                   plant_rhs)
from spacerobot.robot import N_BASE, nominal

XYZ = ("x", "y", "z")
#: Each arm's end-effector outputs (group, components, unit, description): the 12 numbers of
#: RobotDynamics.end_effector_state, in its order. One arm: ``ee.x``; several: ``ee.left.x``.
END_EFFECTOR = (
    ("ee", XYZ, "m", "End-effector position {c}{of} (inertial frame)"),
    ("ee_attitude", ("phi", "theta", "psi"), "rad",
     "End-effector orientation{of}, Euler angle {c} as the base's (R = Rz(psi) Ry(theta) Rx(phi), "
     "inertial frame)"),
    ("ee_velocity", XYZ, "m/s", "End-effector velocity {c}{of} (inertial frame)"),
    ("ee_angular_velocity", XYZ, "rad/s", "End-effector angular velocity {c}{of} (inertial frame)"),
)


class Plant(ArraySlave):
    """Free-flying space robot: 6-DOF base and an n-joint arm, zero gravity."""

    description = "Free-flying space robot (6-DOF base, n-joint arm), Shibabw & Tamiru"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def declare(self):
        robot = nominal()
        coords, channels = robot.coordinates(), robot.channels()
        self.nq = len(coords)
        self.add_parameters(cfg.PlantConfig().parameters())
        for group, what in (("u", "Actuation"), ("d", "Disturbance")):
            self.add_vector(group, channels, C.input, "", lambda m, w=what: f"{w}: {m}")
        self.add_vector("q", coords, C.output, "", lambda m: f"Generalized coordinate: {m}")
        self.add_vector("qd", coords, C.output, "/s", lambda m: f"Rate of the {m}")
        self.ee_groups = [self._add_end_effector(arm.name) for arm in robot.chains()]
        self.add_group("momentum", XYZ, C.output, ("kg.m/s",) * 3,
                       [f"Total linear momentum {a} (inertial frame)" for a in XYZ],
                       derived=True)
        self.add_group("angular_momentum", XYZ, C.output, ("kg.m2/s",) * 3,
                       [f"Angular momentum about the system CoM, {a} (inertial frame)"
                        for a in XYZ], derived=True)
        self.kinetic_energy_slot = self.add_real("kinetic_energy", C.output, "J",
                                                "Total kinetic energy", derived=True)
        self.state_vector = None
        self._outside: set[int] = set()

    def _add_end_effector(self, arm: str) -> list[str]:
        """Declare one arm's end-effector outputs; return their group names."""
        groups = []
        for stem, components, unit, text in END_EFFECTOR:
            group = f"{stem}.{arm}" if arm else stem
            of = f" of the arm {arm}" if arm else ""
            self.add_group(group, components, C.output, (unit,) * 3,
                           [text.format(c=c, of=of) for c in components], derived=True)
            groups.append(group)
        return groups

    def configure(self):
        self.config = cfg.PlantConfig.from_parameters(self.parameters())
        self.dynamics = RobotDynamics(self.config.robot)
        self.domain = PlantDomain(self.dynamics.angles)
        if not self.initialized:
            self.state_vector = np.concatenate((self.config.q0, self.config.qd0))
            check_state(self.state_vector, self.time)

    def compute_outputs(self):
        self.group("q")[:] = self.state_vector[:self.nq]
        self.group("qd")[:] = self.state_vector[self.nq:]

    def compute_derived(self):
        q, qd = self.state_vector[:self.nq], self.state_vector[self.nq:]
        for k, groups in enumerate(self.ee_groups):
            state = self.dynamics.end_effector_state(q, qd, k)
            for i, group in enumerate(groups):
                self.group(group)[:] = state[3 * i:3 * i + 3]
        linear, angular = self.dynamics.momentum(q, qd)
        self.group("momentum")[:] = linear
        self.group("angular_momentum")[:] = angular
        self.values[self.kinetic_energy_slot] = self.dynamics.kinetic_energy(q, qd)

    def advance(self, t, h):
        u = self.group("u") + self.group("d")
        try:
            x = integrate(plant_rhs, t, self.state_vector, u, h, self.config.max_step,
                          self.dynamics, self.domain)
            check_state(x, t + h, self.state_vector)
        except SimulationError as exc:
            raise StepError(str(exc)) from None
        self.state_vector = x
        self._report_limits(t + h)

    def _report_limits(self, t):
        """Log a warning when a joint leaves its position limits (URDF robots have them)."""
        outside = set(self.dynamics.limit_violations(self.state_vector[:self.nq]))
        for i in sorted(outside - self._outside):
            c = self.config.robot.coordinates()[i]
            k = i - N_BASE  # index among the arm joints
            self.log(f"{self.instance_name}: t = {t!r} s: joint {c.name} = "
                     f"{float(self.state_vector[i])!r} {c.unit} is outside its limits "
                     f"[{float(self.dynamics.lower[k])!r}, {float(self.dynamics.upper[k])!r}]",
                     Fmi2Status.warning)
        self._outside = outside

    def internal_state(self):
        return {"x": self.state_vector.tolist()}

    def restore_internal_state(self, state):
        self.state_vector = np.array(state["x"])
