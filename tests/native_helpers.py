"""Fixtures and helpers of the native-FMU tests (tests/test_native*.py).

The native FMUs come from ``build/native`` (``make native``); the session fixture builds them
there only if they are absent or their interface no longer matches the pythonfmu twins (the
Python declarations changed), and skips with the reason when no C++ compiler is found.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NATIVE = ROOT / "build" / "native"
MODELS = ("Plant", "Controller", "Trajectory", "Disturbance")


def model_description(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read("modelDescription.xml").decode()


def without_identity(xml: str) -> str:
    """The text with the two attributes that may differ (guid, generationTool) blanked."""
    return re.sub(r'\s(guid|generationTool)="[^"]*"', r' \1=""', xml)


def _stale(python_dir: Path) -> list[str]:
    out = []
    for m in MODELS:
        native = NATIVE / f"{m}.fmu"
        if not native.is_file() or without_identity(model_description(native)) != \
                without_identity(model_description(python_dir / f"{m}.fmu")):
            out.append(m)
    if not (NATIVE / "SpaceRobot.ssp").is_file():
        out.append("SpaceRobot.ssp")
    return out


def have_compiler() -> bool:
    return any(shutil.which(c) for c in filter(None, (os.environ.get("CXX"), "c++", "g++")))


@pytest.fixture(scope="session")
def native_dir(fmu_dir) -> Path:
    """build/native with the four native FMUs and SpaceRobot.ssp, built if absent or stale."""
    stale = _stale(fmu_dir)
    if stale or os.environ.get("NATIVE_REBUILD"):
        if not have_compiler():
            pytest.skip("no C++ compiler found: the native FMUs cannot be built here")
        run_native_module("build", "--python-fmus", str(fmu_dir), "--out", str(NATIVE))
    return NATIVE


def run_native_module(module: str, *args: str) -> None:
    """Run ``python -m native.<module>`` from the repository root; fail with the tail of its
    output."""
    proc = subprocess.run([sys.executable, "-m", f"native.{module}", *args], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


@pytest.fixture(scope="session", params=["python", "native"])
def any_dir(request, fmu_dir):
    """The folder of the pythonfmu FMUs, then of the native ones (the same test on both)."""
    if request.param == "python":
        return fmu_dir
    return request.getfixturevalue("native_dir")
