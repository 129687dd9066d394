"""Co-simulation master for the space-robot FMUs (and any FMI 2.0 CS system in an SSP).

The master (small modules with one concept each):
    ``ssd``        reading an SSP system description into typed dataclasses
    ``fmu``        one FMU instance (fmpy underneath, batched transfers, errors)
    ``algorithm``  the fixed-step stepping loop, ordered by direct feedthrough
    ``recorder``   where rows go: CSV (streaming, atomic) or memory
    ``__main__``   the command line, ``python -m cosim run ...``
The paper's system and study:
    ``cases``      the wiring and the six cases, written as SSP files (systems/SpaceRobot/)
    ``study``      ``python -m cosim.study``: the six cases, tables, figures, report
    ``metrics``, ``figures``, ``paper`` (Table 4), ``fit`` (the initial deviation)
Evidence and tools:
    ``validate`` (physics checks), ``bench`` (performance), ``libcosim_run`` (second engine),
    ``crosscheck`` (FMI cross-check files), ``campaign`` (sampling campaigns, local or Dask)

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
