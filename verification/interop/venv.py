"""CoFmuPy's own venv: CoFmuPy pins old fmpy and pythonfmu, so it runs beside ours, never in it.

    python -m verification.interop setup-cofmupy [VENV]

creates it with ``python -m venv`` and pip from PyPI (``make interop`` does it first).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from .runs import DEFAULT_VENV, EngineUnavailable

#: What CoFmuPy's venv gets from PyPI: CoFmuPy itself (it pins its own fmpy and pythonfmu) and
#: pinocchio for the Plant FMU, at this project's version (the FMUs carry pythonfmu and our
#: packages in their resources, numpy comes with CoFmuPy).
COFMUPY_REQUIREMENTS = ("cofmupy>=1.0,<1.1",)


def cofmupy_requirements() -> list[str]:
    """The pip requirements of CoFmuPy's venv."""
    from importlib.metadata import version
    return [*COFMUPY_REQUIREMENTS, f"pin=={version('pin')}"]


def ensure_cofmupy_venv(venv: Path = DEFAULT_VENV, timeout: float = 900) -> Path:
    """Create CoFmuPy's venv (``python -m venv``, pip from PyPI) unless it is there with the
    same requirements; return its interpreter. EngineUnavailable names what failed."""
    venv = Path(venv)
    python = venv / "bin" / "python"
    reqs = cofmupy_requirements()
    stamp = venv / ".installed"
    if python.is_file() and stamp.is_file() and stamp.read_text().split() == reqs:
        return python
    try:
        if not python.is_file():
            made = subprocess.run([sys.executable, "-m", "venv", str(venv)], capture_output=True,
                                  text=True, timeout=120)
            if made.returncode:
                raise EngineUnavailable(f"python -m venv {venv} failed: {made.stderr.strip()}")
        pip = subprocess.run([str(python), "-m", "pip", "install", "--quiet",
                              "--disable-pip-version-check", *reqs],
                             capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise EngineUnavailable(f"pip install {' '.join(reqs)} timed out after {timeout:g} s "
                                "(no registry?)") from None
    if pip.returncode:
        tail = [ln for ln in pip.stderr.splitlines() if ln.startswith("ERROR")] or \
            pip.stderr.strip().splitlines()[-1:]
        raise EngineUnavailable(f"pip install {' '.join(reqs)} into {venv} failed: "
                                f"{tail[0] if tail else pip.returncode}")
    stamp.write_text("\n".join(reqs) + "\n")
    return python


def cofmupy_python(venv: Path) -> Path:
    """The venv's interpreter, or EngineUnavailable saying how to create it."""
    python = Path(venv) / "bin" / "python"
    if not python.is_file():
        raise EngineUnavailable(f"no CoFmuPy venv at {venv} (`make interop` creates it: "
                                "pip install cofmupy pin)")
    return python
