"""Native FMUs for robots of n = 1 and 6 joints, from the pythonfmu twins of those robots.

``build_fmus.py --robot FILE`` builds the twins for an n-joint robot; ``native.build`` writes
each twin's model description, variable table and robot table and zips them with the binaries
of ``make native`` (robot-independent: nothing is compiled for a new robot). The native SSP
then runs through our master and must give the twin SSP's numbers: bit for bit on this machine.
"""
from __future__ import annotations

import numpy as np
import pytest

import cosim
from fmus import build as build_fmus
from native import build as native_build
from native_helpers import native_dir  # noqa: F401
from spacerobot import robot

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
OPTIONS = {"base": "chain", "collection": "small", "pinocchio": "headers"}


@pytest.mark.parametrize("n", [1, 6])
def test_native_fmus_for_n_joints_equal_their_twins(native_dir, tmp_path, n):  # noqa: F811
    twins = tmp_path / "twins"
    twins.mkdir()
    robot_file = twins / "robot.toml"
    robot_file.write_text(robot.nominal().with_links(n).to_toml())
    assert build_fmus.main(["--out", str(twins), "--robot", str(robot_file)]) == 0
    native = tmp_path / "native"
    ssp = native_build.build(twins, native, OPTIONS, jobs=1)["ssp"]
    for case in ("fsmc", "smc"):  # the variants of an SSP built for a robot file
        python = cosim.simulate(twins / "SpaceRobot.ssp", variant=case, stop=2.0)
        ours = cosim.simulate(ssp, variant=case, stop=2.0)
        assert sum(k.startswith("Plant.q.th") and k[10:].isdigit() for k in ours) == n
        for key in python:
            np.testing.assert_array_equal(ours[key], python[key], err_msg=f"{case} {key}")
        assert python[f"Plant.q.th{n}"][-1] != python[f"Plant.q.th{n}"][0]  # it moved
