"""Co-simulation master for the space-robot FMUs (and any FMI 2.0 CS system in an SSP).

Modules: ``ssd`` (system description), ``fmu`` (one FMU instance), ``algorithm`` (the stepping
master), ``recorder`` (CSV / memory), ``cases`` (the paper's six cases as SSP files),
``__main__`` (command line). Typical use::

    from cosim import simulate
    result = simulate("build/SpaceRobot.ssp", variant="smc-nominal", stop=30)
"""
from __future__ import annotations

from pathlib import Path

from .algorithm import CoSimulation
from .fmu import FmiError
from .recorder import CsvRecorder, MemoryRecorder, read_csv
from .ssd import SystemDescriptionError, read_system_description

__all__ = ["CoSimulation", "CsvRecorder", "FmiError", "MemoryRecorder", "SystemDescriptionError",
           "read_csv", "read_system_description", "simulate"]


def simulate(system: str | Path, variant: str | None = None, stop: float | None = None,
             step: float | None = None, record: list[str] | None = None) -> dict:
    """Run an SSP system (variant) and return ``{"time": ..., "Component.variable": ...}`` arrays."""
    sim = CoSimulation(read_system_description(system, variant), record=record)
    return sim.run(stop=stop, step=step, recorder=MemoryRecorder()).result()
