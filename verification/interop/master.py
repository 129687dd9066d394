"""Our master as an engine of the matrix: Gauss-Seidel by feedthrough (the reference of every
difference) and its Jacobi schedule."""
from __future__ import annotations

import time

from .runs import Run, case_system


def run_master(ssp, case: str, stop: float, step: float, applied: dict | None = None,
               overrides: dict | None = None) -> Run:
    """Our master (Gauss-Seidel by feedthrough) on the case, or with only ``applied``."""
    from cosim import CoSimulation, MemoryRecorder
    sim = CoSimulation(case_system(ssp, case, applied, overrides))
    order = list(sim.order)
    start = time.perf_counter()
    result = sim.run(stop=stop, step=step, start=0.0, recorder=MemoryRecorder()).result()
    return Run(result, time.perf_counter() - start, applied, facts={
        "loads": "the SSP unchanged (every variant)",
        "strings": ("yes: fmi2SetString / fmi2SetBoolean from the .ssv "
                    "(`FmuInstance.set_start_values`)"),
        "order": "Gauss-Seidel by direct feedthrough: " + ", ".join(order),
        "what": "`cosim.simulate`"})


def run_jacobi(ssp, case: str, stop: float, step: float) -> Run:
    """Our master's Jacobi schedule: every FMU steps with the inputs transferred after the
    previous step, then all outputs are transferred."""
    import cosim
    start = time.perf_counter()
    result = cosim.simulate(ssp, variant=case, stop=stop, step=step, algorithm="jacobi")
    return Run(result, time.perf_counter() - start, facts={
        "loads": "the SSP unchanged (every variant)",
        "what": '`cosim.simulate(..., algorithm="jacobi")`',
        "strings": "yes: fmi2SetString / fmi2SetBoolean from the .ssv",
        "order": "none: Jacobi (every FMU steps, then every output is transferred)"})
