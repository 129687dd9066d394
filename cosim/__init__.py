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
    ``fmulog``     what the FMUs log: printed as it happens, repeats counted, kept in the
                   run's status
    ``info``       what a system holds: variants, FMUs, parameters per variant, connections,
                   the step order (``python -m cosim info``)
    ``__main__``   the command line, ``python -m cosim run ...`` and ``info``

Typical use::

    from cosim import simulate
    result = simulate("build/SpaceRobot.ssp", variant="smc-nominal", stop=30,
                      parameters={"Controller.Ks.th2": 6.0})
    result["Plant.q.th2"], result.status["warnings"], result.log
"""
from __future__ import annotations

from pathlib import Path

from .algorithm import ALGORITHMS, Algorithm, GaussSeidel, Jacobi
from .execution import CoSimulation, Interrupted, RecordingError, check_run_arguments
from .fmu import FmiError, NonFiniteOutput, SimulationError
from .fmulog import LogOptions
from .recorder import CsvRecorder, MemoryRecorder, OutputError, Recorder, Result, read_csv
from .ssd import SystemDescriptionError, read_system_description, with_parameters

__all__ = ["ALGORITHMS", "Algorithm", "CoSimulation", "CsvRecorder", "FmiError", "GaussSeidel",
           "Interrupted", "Jacobi", "LogOptions", "MemoryRecorder", "NonFiniteOutput",
           "OutputError", "Recorder", "RecordingError", "Result", "SimulationError",
           "SystemDescriptionError", "check_run_arguments", "read_csv",
           "read_system_description", "simulate", "with_parameters"]


def simulate(system: str | Path, variant: str | None = None, stop: float | None = None,
             step: float | None = None, record: list[str] | None = None,
             algorithm: str | Algorithm = "gauss-seidel", start: float | None = None,
             parameters: dict | None = None, log=None) -> Result:
    """Run an SSP system (variant) and return ``{"time": ..., "Component.variable": ...}`` arrays
    (a ``Result``: also ``.status``, the run's status with its ``warnings`` count, and
    ``.log``, what the FMUs logged).

    ``algorithm`` is ``"gauss-seidel"`` (default: feedthrough order, no hidden delay) or
    ``"jacobi"`` (libcosim's schedule); times in s; defaults from the SSD's DefaultExperiment.
    ``parameters`` ``{"Component.variable": value}`` override the variant's parameter sets
    (checked against the FMU's variables as .ssv values are; an unknown name is refused with
    the nearest ones). ``log``: what of the FMUs' logs is printed (``cosim.fmulog``; default
    ``"warning"``: warnings and errors on stderr as they happen, repeats counted).
    """
    description = read_system_description(system, variant)
    if parameters:
        description = with_parameters(description, parameters, origin="parameters=")
    sim = CoSimulation(description, record=record, algorithm=algorithm, log=log)
    return sim.run(stop=stop, step=step, start=start, recorder=MemoryRecorder()).result()
