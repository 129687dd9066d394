"""Shared fixtures. FMUs are built once per session into a temporary folder (integration tier)."""
from __future__ import annotations

from pathlib import Path

import pytest

from fmus import build as build_fmus

#: Tiers run on demand only, not by `make test` / CI (README, "Tests"): option -> test files.
ON_DEMAND = {"--win64": {"test_native_win64.py"}}


def pytest_addoption(parser):
    parser.addoption("--win64", action="store_true",
                     help="also run the win64 tier (make test-win64: cross-compiles the native "
                          "FMUs with PyPI's zig, minutes on 2 cores, and runs them under wine)")


def pytest_ignore_collect(collection_path, config):
    """Leave out the on-demand tiers from a run of the suite unless their option is given (not
    skipped: not collected; a test file named on the command line is always collected)."""
    return any(collection_path.name in files and not config.getoption(option)
               for option, files in ON_DEMAND.items()) or None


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
