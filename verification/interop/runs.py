"""What every engine adapter returns (``Run``), how two runs are compared, and the case's system.

Every adapter (``master``, ``libcosim``, ``fmpy_ssp``, ``cofmupy``, ``c_host``) returns a ``Run``
whose rows are aligned to t_n = n h, so that ``difference`` can compare any two of them.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SSP = ROOT / "build" / "SpaceRobot.ssp"
DEFAULT_VENV = ROOT / "build" / "venv-cofmupy"
DEFAULT_NATIVE_SSP = ROOT / "build" / "native" / "SpaceRobot.ssp"
DEFAULT_HOST = ROOT / "build" / "hosts" / "fmi2host"
DEFAULT_OUT = ROOT / "docs" / "interop.md"
#: The compared variable groups: (label, key prefix, unit).
COMPARED = (("Plant.q", "Plant.q.", "m | rad"), ("Controller.u", "Controller.u.", "N | N.m"))
#: Below this, two runs are the same up to rounding (m, rad, N, N.m).
SAME = 1e-9


@dataclass
class Run:
    """One engine run, its rows aligned to t_n = n h (``result["time"]``).

    ``applied``: ``{component: {parameter: value}}`` the engine actually set (None: every
    parameter of the case). ``plant_u0``: the Plant's ``u.*`` inputs at its first fmi2DoStep
    (None: the row t0 of ``result``). ``facts``: cells of the matrix this engine states itself.
    """

    result: dict
    wall: float
    applied: dict | None = None
    plant_u0: dict | None = None
    facts: dict = field(default_factory=dict)


class EngineUnavailable(RuntimeError):
    """The engine cannot run here; the message says why (it becomes the matrix row)."""


def aligned(labels: np.ndarray, columns: dict, step: float, lag: int, stop: float) -> dict:
    """Rows re-labelled to t_n = n h: ``lag = 1`` when the row labelled t_n holds the values
    after the step to t_n+1 (fmpy.simulate_ssp, CoFmuPy); rows past ``stop`` are dropped."""
    n = np.rint(np.asarray(labels) / step).astype(int) + lag
    keep = n <= int(round(stop / step))
    out = {"time": n[keep] * step}
    out.update({k: np.asarray(v)[keep] for k, v in columns.items() if k != "time"})
    return out


def difference(a: dict, b: dict, prefix: str, step: float) -> float:
    """Largest |a - b| over the variables named ``prefix*`` and the time points both have."""
    ia = np.rint(a["time"] / step).astype(int)
    ib = np.rint(b["time"] / step).astype(int)
    common, pa, pb = np.intersect1d(ia, ib, return_indices=True)
    keys = [k for k in b if k.startswith(prefix)]
    if not len(common) or not keys or any(k not in a for k in keys):
        raise KeyError(f"no common time points or variables {prefix}* to compare")
    return max(float(np.max(np.abs(a[k][pa] - b[k][pb]))) for k in keys)


def first_common(a: dict, b: dict, prefix: str, step: float) -> tuple[float, np.ndarray]:
    """(time, a - b) of the variables ``prefix*`` (in ``b``'s key order) at the first time both
    have."""
    ia = np.rint(a["time"] / step).astype(int)
    ib = np.rint(b["time"] / step).astype(int)
    common, pa, pb = np.intersect1d(ia, ib, return_indices=True)
    keys = [k for k in b if k.startswith(prefix)]
    return float(common[0] * step), np.array([a[k][pa[0]] - b[k][pb[0]] for k in keys])


def fmt(x: float) -> str:
    """A difference in a cell: "0" when exactly zero, else two significant digits."""
    return "0" if x == 0 else f"{x:.2g}"


def case_system(ssp, case, applied: dict | None = None, overrides: dict | None = None):
    """The case's system description; with only the ``applied`` parameters if given, after
    ``overrides`` (``{"Component.variable": value}``) are laid over the case's."""
    from cosim import read_system_description
    from cosim.ssd import with_parameters
    system = with_parameters(read_system_description(ssp, case), overrides or {})
    if applied is None:
        return system
    comps = {n: dataclasses.replace(c, parameters=dict(applied.get(n, {})))
             for n, c in system.components.items()}
    return dataclasses.replace(system, components=comps)


def display_path(path: Path) -> str:
    """``path`` relative to the repository if it is inside it."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)
