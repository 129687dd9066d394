"""Shared fixtures. FMUs are built once per session into a temporary folder (integration tier).

In CI (``.ci/run`` sets SPACEROBOT_CI=1) a skipped test fails the run unless it is listed in
EXPECTED_CI_SKIPS: there every tool is installed, so a skip means a broken build or set-up, not
an absent tool (locally a test that needs a missing tool skips with the reason)."""
from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from fmus import build as build_fmus

#: Tiers run on demand only, not by `make test` / CI (README, "Tests"): option -> test files.
ON_DEMAND = {"--win64": {"test_native_win64.py"}}


#: (node id pattern, reason pattern, why it may skip even in CI)
EXPECTED_CI_SKIPS: list[tuple[str, str, str]] = [
    (r"test_the_robot_floor_is_the_master_bit_for_bit\[paper_arm\]", r"paper's variants",
     "the robot floor runs a robot's fsmc variant; the paper arm's SSP has the paper's six "
     "(its floor is native_floor, compared in tests/test_native_equality.py)"),
]


def pytest_sessionfinish(session, exitstatus):
    """In CI, an unexpected skip turns a passing run into a failing one (listed on stderr)."""
    if not os.environ.get("SPACEROBOT_CI") or exitstatus not in (0,):
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    skipped = reporter.stats.get("skipped", []) if reporter else []
    unexpected = []
    for report in skipped:
        reason = str(report.longrepr[-1]) if isinstance(report.longrepr, tuple) else str(report.longrepr)
        if not any(re.search(n, report.nodeid) and re.search(r, reason)
                   for n, r, _ in EXPECTED_CI_SKIPS):
            unexpected.append(f"{report.nodeid}: {reason}")
    if unexpected:
        import sys
        print(f"\nCI: {len(unexpected)} unexpected skip(s) (every tool is installed in CI; "
              "tests/conftest.py EXPECTED_CI_SKIPS lists the allowed ones):", file=sys.stderr)
        for line in unexpected:
            print("  " + line, file=sys.stderr)
        session.exitstatus = 1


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
