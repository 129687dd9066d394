"""Trajectory FMU: rest-to-rest quintic per coordinate, held after tf (spacerobot.trajectory)."""
from pythonfmu import Fmi2Causality as C
from pythonfmu.default_experiment import DefaultExperiment

from fmus.common.slave import ArraySlave
from spacerobot import config as cfg
from spacerobot.robot import nominal
from spacerobot.trajectory import quintic


class Trajectory(ArraySlave):
    """Desired q, qd, qdd of the paper's manoeuvre (Section 3.3)."""

    description = "Quintic rest-to-rest trajectory generator, Shibabw & Tamiru Section 3.3"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def declare(self):
        self.add_parameters(cfg.TrajectoryConfig().parameters())
        coords = nominal().coordinates()
        for group, suffix, what in (("q_des", "", "Desired"), ("qd_des", "/s", "Desired rate of"),
                                    ("qdd_des", "/s2", "Desired acceleration of")):
            self.add_vector(group, coords, C.output, suffix, lambda m, w=what: f"{w} {m}")

    def configure(self):
        self.config = cfg.TrajectoryConfig.from_parameters(self.parameters())

    def compute_outputs(self):
        c = self.config
        q, qd, qdd = quintic(self.time, c.q_start, c.q_end, c.t0, c.tf)
        self.group("q_des")[:] = q
        self.group("qd_des")[:] = qd
        self.group("qdd_des")[:] = qdd
