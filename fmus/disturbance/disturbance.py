"""Disturbance FMU: the paper's external disturbance profile (spacerobot.disturbance)."""
from pythonfmu import Fmi2Causality as C
from pythonfmu.default_experiment import DefaultExperiment

from fmus.common.slave import ArraySlave
from spacerobot import config as cfg
from spacerobot.robot import nominal


class Disturbance(ArraySlave):
    """Sinusoidal disturbance wrench on base and joints (Section 5)."""

    description = "External disturbance of Shibabw & Tamiru Section 5, per actuation channel"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def declare(self):
        self.add_parameters(cfg.DisturbanceConfig().parameters())
        self.add_vector("d", nominal().channels(), C.output, "",
                        lambda m: f"Disturbance on the {m}")

    def configure(self):
        self.profile = cfg.DisturbanceConfig.from_parameters(self.parameters()).profile

    def compute_outputs(self):
        self.group("d")[:] = self.profile(self.time)
