"""libcosim (Open Simulation Platform, through libcosimpy) as an engine of the matrix: the SSP
variant as packed (``verification.libcosim_run``)."""
from __future__ import annotations

import time

from .runs import EngineUnavailable, Run


def run_libcosim(ssp, case: str, stop: float, step: float) -> Run:
    """libcosim (libcosimpy) on the SSP variant as packed."""
    try:
        import libcosimpy  # noqa: F401
    except ImportError as exc:
        raise EngineUnavailable(f"libcosimpy is not installed ({exc})") from None
    from verification.libcosim_run import run_libcosim as lc
    start = time.perf_counter()
    result = lc(ssp, case, stop, step)
    return Run(result, time.perf_counter() - start, facts={
        "loads": "the SSP unchanged (`<variant>.ssd`)", "what": "libcosimpy",
        "strings": "yes: libcosim's SSP reader sets them from the .ssv",
        "order": "none: Jacobi (fixed_step_algorithm: all FMUs step, then outputs transferred)"})
