"""Disturbance FMU: the paper's external disturbance profile (spacerobot.disturbance)."""
from pythonfmu import Fmi2Causality as C
from pythonfmu.default_experiment import DefaultExperiment

from fmus.common.slave import SpaceRobotSlave
from spacerobot import config as cfg
from spacerobot.disturbance import DisturbanceProfile


class Disturbance(SpaceRobotSlave):
    """Sinusoidal disturbance wrench on base and joints (Section 5)."""

    description = "External disturbance of Shibabw & Tamiru Section 5, per actuation channel"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def declare(self):
        self.add_parameters(cfg.disturbance_parameters(DisturbanceProfile()), cfg.describe)
        self.add_group("d", cfg.CHANNELS, C.output, cfg.CHANNEL_UNITS,
                       [f"Disturbance on the {m}" for m in cfg.CHANNEL_MEANING])

    def configure(self):
        self.profile = cfg.disturbance_from_parameters(self.parameters())

    def compute_outputs(self):
        self.group("d")[:] = self.profile(self.time)
