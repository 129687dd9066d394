"""Plant FMU: the free-flying space robot (equations: fmus/plant/README.md, spacerobot.dynamics).

Inputs: physical actuation u and disturbance d (same 9 channels, added). Outputs: q, qd,
end-effector position, and diagnostics (linear momentum, angular momentum about the system CoM,
kinetic energy). Integrates internally with RK4 (spacerobot.integrator).
"""
import numpy as np
from pythonfmu import Fmi2Causality as C
from pythonfmu.default_experiment import DefaultExperiment

from fmus.common.slave import SpaceRobotSlave, StepError
from spacerobot import config as cfg
from spacerobot.dynamics import RobotDynamics
from spacerobot.integrator import SimulationError, check_state, integrate, plant_rhs

XYZ = ("x", "y", "z")


class Plant(SpaceRobotSlave):
    """Free-flying 9-DOF space robot: 6-DOF base and a 3-joint arm, zero gravity."""

    description = "Free-flying space robot (6-DOF base, 3-joint arm), Shibabw & Tamiru"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def declare(self):
        self.add_parameters(cfg.PlantConfig().to_parameters(), cfg.describe)
        for group, what in (("u", "Actuation"), ("d", "Disturbance")):
            self.add_group(group, cfg.CHANNELS, C.input, cfg.CHANNEL_UNITS,
                           [f"{what}: {m}" for m in cfg.CHANNEL_MEANING])
        self.add_group("q", cfg.COORDINATES, C.output, cfg.COORDINATE_UNITS,
                       [f"Generalized coordinate: {m}" for m in cfg.COORDINATE_MEANING])
        self.add_group("qd", cfg.COORDINATES, C.output, [f"{u}/s" for u in cfg.COORDINATE_UNITS],
                       [f"Rate of the {m}" for m in cfg.COORDINATE_MEANING])
        self.add_group("ee", XYZ, C.output, ("m",) * 3,
                       [f"End-effector position {a} (inertial frame)" for a in XYZ],
                       derived=True)
        self.add_group("momentum", XYZ, C.output, ("kg.m/s",) * 3,
                       [f"Total linear momentum {a} (inertial frame)" for a in XYZ],
                       derived=True)
        self.add_group("angular_momentum", XYZ, C.output, ("kg.m2/s",) * 3,
                       [f"Angular momentum about the system CoM, {a} (inertial frame)"
                        for a in XYZ], derived=True)
        self.kinetic_energy_slot = self.add_real("kinetic_energy", C.output, "J",
                                                "Total kinetic energy", derived=True)
        self.state = None

    def configure(self):
        self.config = cfg.PlantConfig.from_parameters(self.parameters())
        self.dynamics = RobotDynamics(self.config.robot)
        if not self.initialized:
            self.state = np.concatenate((self.config.q0, self.config.qd0))
            check_state(self.state, self.time)

    def compute_outputs(self):
        self.group("q")[:] = self.state[:9]
        self.group("qd")[:] = self.state[9:]

    def compute_derived(self):
        q, qd = self.state[:9], self.state[9:]
        self.group("ee")[:] = self.dynamics.end_effector_position(q)
        linear, angular = self.dynamics.momentum(q, qd)
        self.group("momentum")[:] = linear
        self.group("angular_momentum")[:] = angular
        self.values[self.kinetic_energy_slot] = self.dynamics.kinetic_energy(q, qd)

    def advance(self, t, h):
        u = self.group("u") + self.group("d")
        x = integrate(plant_rhs, t, self.state, u, h, self.config.max_step, self.dynamics)
        try:
            check_state(x, t + h, self.state)
        except SimulationError as exc:
            raise StepError(str(exc)) from None
        self.state = x

    def internal_state(self):
        return {"x": self.state.tolist()}

    def restore_internal_state(self, state):
        self.state = np.array(state["x"])
