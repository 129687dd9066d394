"""A generic FMI 2.0 co-simulation master for systems described in SSP 1.0.

It knows no robot and no paper: it reads a system description, loads its FMUs with fmpy,
steps them with a fixed-step algorithm and records the outputs. Modules, one concept each:
    ``ssd``        reading an SSP system description into typed dataclasses
    ``fmu``        one FMU instance (fmpy underneath, batched transfers, errors)
    ``algorithm``  the fixed-step stepping algorithms (Gauss-Seidel by feedthrough, Jacobi)
    ``recorder``   where rows go: CSV (streaming, atomic) or memory
    ``__main__``   the command line, ``python -m cosim run ...``

Typical use::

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
