"""Controller FMU: the SMC / FSMC tracking law and the reaching laws beyond the paper, with its
own nominal model (spacerobot.control).

Direct feedthrough: the outputs at t depend on the inputs at t. The integral of the tracking
error and the super-twisting state advance in doStep (forward Euler over the communication
step); both are part of the FMU state.
"""
import numpy as np
from pythonfmu import Fmi2Causality as C
from pythonfmu.default_experiment import DefaultExperiment

from fmus.common.slave import ArraySlave
from spacerobot import config as cfg
from spacerobot.control import advance_twisting, integrate_error, sliding_surface
from spacerobot.robot import nominal


class Controller(ArraySlave):
    """Sliding-mode (SMC) or fuzzy sliding-mode (FSMC) controller, Section 3."""

    description = "SMC / FSMC trajectory-tracking controller, Shibabw & Tamiru Section 3"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)
    feedthrough = True

    def declare(self):
        robot = nominal()
        coords = robot.coordinates()
        self.add_parameters(cfg.ControllerConfig().parameters())
        for group, suffix, what in (("q", "", "Measured"), ("qd", "/s", "Measured rate of"),
                                    ("q_des", "", "Desired"), ("qd_des", "/s", "Desired rate of"),
                                    ("qdd_des", "/s2", "Desired acceleration of")):
            self.add_vector(group, coords, C.input, suffix, lambda m, w=what: f"{w} {m}")
        self.add_vector("u", robot.channels(), C.output, "", lambda m: f"Actuation: {m}")
        self.add_vector("s", coords, C.output, "/s", lambda m: f"Sliding surface of the {m}")
        self.e_int = np.zeros(len(coords))
        self.twist = np.zeros(len(coords))  # STSMC's v
        self.output_dependencies = {"s": ("q", "qd", "q_des", "qd_des")}

    def configure(self):
        self.config = cfg.ControllerConfig.from_parameters(self.parameters())
        self.law = self.config.law()

    def compute_outputs(self):
        g = self.group
        u, s = self.law.output(g("q"), g("qd"), g("q_des"), g("qd_des"), g("qdd_des"), self.e_int,
                               self.twist)
        g("u")[:] = u
        g("s")[:] = s

    def advance(self, t, h):
        c, g = self.config, self.group
        if c.mode == "STSMC":  # s at t from the held inputs (the outputs may not be computed)
            s = sliding_surface(g("q_des") - g("q"), g("qd_des") - g("qd"), self.e_int, c.gains)
            self.twist = advance_twisting(self.twist, s, h, c.mode, c.reaching)
        self.e_int = integrate_error(self.e_int, self.group("q_des") - self.group("q"), h)

    def internal_state(self):
        return {"e_int": self.e_int.tolist(), "twist": self.twist.tolist()}

    def restore_internal_state(self, state):
        self.e_int = np.array(state["e_int"])
        self.twist = np.array(state["twist"])
