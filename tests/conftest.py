"""Shared fixtures. FMUs are built once per session into a temporary folder (integration tier)."""
from __future__ import annotations

from pathlib import Path

import pytest

from fmus import build as build_fmus


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """A folder with the four FMUs and SpaceRobot.ssp, freshly built from the sources."""
    out = tmp_path_factory.mktemp("build")
    for identifier in build_fmus.FMUS:
        build_fmus.build_fmu(identifier, out)
    build_fmus.build_ssp(out)
    return out


@pytest.fixture(scope="session")
def ssp(fmu_dir) -> Path:
    """The packed system, SpaceRobot.ssp."""
    return fmu_dir / "SpaceRobot.ssp"
