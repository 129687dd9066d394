"""A generic FMI 2.0 co-simulation master for systems described in SSP 1.0.

It knows no robot and no paper: it reads a system description, loads its FMUs with fmpy,
steps them with a fixed-step algorithm and records the outputs. Modules, one concept each
(as libcosim separates algorithm, observer and execution):
    ``ssd``        reading an SSP system description, strictly, into typed dataclasses
    ``fmu``        one FMU instance (fmpy underneath, batched typed transfers, errors)
    ``checks``     the system description checked against the FMUs' model descriptions
    ``transfer``   what moves between the FMUs: the outputs vector and the batched transfers
    ``algorithm``  the stepping algorithms behind one interface (Gauss-Seidel by feedthrough,
                   libcosim's Jacobi); an algorithm owns the FMUs it steps
    ``execution``  ``CoSimulation``: loads and checks, attaches the FMUs to the algorithm,
                   runs the loop (in Python, or in C: ``kernel``)
    ``recorder``   the ``Recorder`` interface and two recorders: CSV (streaming,
                   block-formatted, atomic, locked) and memory
    ``__main__``   the command line, ``python -m cosim run ...``

Typical use::

    from cosim import simulate
    result = simulate("build/SpaceRobot.ssp", variant="smc-nominal", stop=30)
"""
from __future__ import annotations

from pathlib import Path

from .algorithm import ALGORITHMS, Algorithm, GaussSeidel, Jacobi
from .execution import CoSimulation, Interrupted, RecordingError, check_run_arguments
from .fmu import FmiError, NonFiniteOutput, SimulationError
from .recorder import CsvRecorder, MemoryRecorder, OutputError, Recorder, read_csv
from .ssd import SystemDescriptionError, read_system_description

__all__ = ["ALGORITHMS", "Algorithm", "CoSimulation", "CsvRecorder", "FmiError", "GaussSeidel",
           "Interrupted", "Jacobi", "MemoryRecorder", "NonFiniteOutput", "OutputError",
           "Recorder", "RecordingError", "SimulationError", "SystemDescriptionError",
           "check_run_arguments", "read_csv", "read_system_description", "simulate"]


def simulate(system: str | Path, variant: str | None = None, stop: float | None = None,
             step: float | None = None, record: list[str] | None = None,
             algorithm: str | Algorithm = "gauss-seidel", start: float | None = None) -> dict:
    """Run an SSP system (variant) and return ``{"time": ..., "Component.variable": ...}`` arrays.

    ``algorithm`` is ``"gauss-seidel"`` (default: feedthrough order, no hidden delay) or
    ``"jacobi"`` (libcosim's schedule); times in s; defaults from the SSD's DefaultExperiment.
    """
    sim = CoSimulation(read_system_description(system, variant), record=record,
                       algorithm=algorithm)
    return sim.run(stop=stop, step=step, start=start, recorder=MemoryRecorder()).result()
