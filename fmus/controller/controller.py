"""Controller FMU: SMC / FSMC tracking law with its own nominal model (spacerobot.control).

Direct feedthrough: the outputs at t depend on the inputs at t. The integral of the tracking
error advances in doStep (forward Euler over the communication step).
"""
import numpy as np
from pythonfmu import Fmi2Causality as C
from pythonfmu.default_experiment import DefaultExperiment

from fmus.common.slave import SpaceRobotSlave
from spacerobot import config as cfg
from spacerobot.control import SlidingModeController, integrate_error
from spacerobot.dynamics import RobotDynamics


class Controller(SpaceRobotSlave):
    """Sliding-mode (SMC) or fuzzy sliding-mode (FSMC) controller, Section 3."""

    description = "SMC / FSMC trajectory-tracking controller, Shibabw & Tamiru Section 3"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)
    feedthrough = True

    def declare(self):
        self.add_parameters(cfg.ControllerConfig().to_parameters(), cfg.describe)
        rates = [u + "/s" for u in cfg.COORDINATE_UNITS]
        for group, units, what in (("q", cfg.COORDINATE_UNITS, "Measured"),
                                   ("qd", rates, "Measured rate of"),
                                   ("q_des", cfg.COORDINATE_UNITS, "Desired"),
                                   ("qd_des", rates, "Desired rate of"),
                                   ("qdd_des", [u + "/s2" for u in cfg.COORDINATE_UNITS],
                                    "Desired acceleration of")):
            self.add_group(group, cfg.COORDINATES, C.input, units,
                           [f"{what} {m}" for m in cfg.COORDINATE_MEANING])
        self.add_group("u", cfg.CHANNELS, C.output, cfg.CHANNEL_UNITS,
                       [f"Actuation: {m}" for m in cfg.CHANNEL_MEANING])
        self.add_group("s", cfg.COORDINATES, C.output, rates,
                       [f"Sliding surface of the {m}" for m in cfg.COORDINATE_MEANING])
        self.e_int = np.zeros(9)
        self.output_dependencies = {"s": ("q", "qd", "q_des", "qd_des")}

    def configure(self):
        c = cfg.ControllerConfig.from_parameters(self.parameters())
        self.law = SlidingModeController(RobotDynamics(c.model), c.gains, c.mode, c.fuzzy)

    def compute_outputs(self):
        g = self.group
        u, s = self.law.output(g("q"), g("qd"), g("q_des"), g("qd_des"), g("qdd_des"), self.e_int)
        g("u")[:] = u
        g("s")[:] = s

    def advance(self, t, h):
        self.e_int = integrate_error(self.e_int, self.group("q_des") - self.group("q"), h)

    def internal_state(self):
        return {"e_int": self.e_int.tolist()}

    def restore_internal_state(self, state):
        self.e_int = np.array(state["e_int"])
