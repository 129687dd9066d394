"""FMUs and SSP for a robot of any size: ``build_fmus.py --robot FILE`` with n = 1, 3 and 6 joints.

Each build is checked as an FMU (fmpy validation, the variables a robot of n joints has), for
physics (free flight of the Plant FMU alone conserves linear and angular momentum and energy)
and as a system (the master on the built SSP equals the monolithic loop of the same robot).
"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import cosim
from fmu_helpers import assert_free_flight_conserves
from fmus import build as build_fmus
from spacerobot import robot, variants
from spacerobot.simulation import simulate

pytestmark = pytest.mark.fmu
JOINTS = (1, 3, 6)


@pytest.fixture(scope="module", params=JOINTS, ids=lambda n: f"n{n}")
def built(request, tmp_path_factory):
    """(robot description, folder with the four FMUs and SpaceRobot.ssp) for n joints."""
    n = request.param
    out = tmp_path_factory.mktemp(f"robot_n{n}")
    desc = robot.nominal().with_links(n)
    robot_file = out / "robot.toml"
    robot_file.write_text(desc.to_toml())
    assert build_fmus.main(["--out", str(out), "--robot", str(robot_file)]) == 0
    return robot.load(robot_file), out


def test_every_fmu_is_valid_and_sized_by_the_robot(built):
    desc, out = built
    n = desc.n_joints
    for name in build_fmus.FMUS:
        assert validate_fmu(str(out / f"{name}.fmu")) == [], name
    md = read_model_description(str(out / "Plant.fmu"))
    names = {v.name for v in md.modelVariables}
    assert {f"q.th{i}" for i in range(1, n + 1)} <= names and f"q.th{n + 1}" not in names
    assert sum(v.name.startswith("u.") for v in md.modelVariables) == 6 + n
    assert f"link{n}.mass" in names and f"link{n + 1}.mass" not in names
    ctrl = read_model_description(str(out / "Controller.fmu"))
    assert sum(v.name.startswith("Kp.") for v in ctrl.modelVariables) == 6 + n


def test_free_flight_conserves_momentum_and_energy(built):
    """No input, every coordinate moving: momentum and energy stay constant. Tolerance 1e-9
    relative: RK4 at 1 ms conserves them to ~1e-13 over 2 s (docs/validation.md)."""
    desc, out = built
    rates = {f"qd0.{c.name}": 0.05 * (k + 1) * (-1) ** k
             for k, c in enumerate(desc.coordinates())}
    assert_free_flight_conserves(out / "Plant.fmu", desc.coordinates(), stop=2.0, rates=rates)


def test_master_equals_the_monolithic_loop(built):
    """The master on the built SSP gives the same states as the monolithic loop of the same
    robot and case, bit for bit (same operations in the same order)."""
    desc, out = built
    case = variants.of_robot(desc)[0]
    stop = 1.0
    result = cosim.simulate(out / "SpaceRobot.ssp", variant=case, stop=stop, step=1e-3)
    ref = simulate(variants.closed_loop(case, desc=desc), stop=stop, step=1e-3)
    for k, c in enumerate(desc.coordinates()):
        np.testing.assert_array_equal(result[f"Plant.q.{c.name}"], ref["q"][:, k])
    for k, c in enumerate(desc.channels()):
        np.testing.assert_array_equal(result[f"Controller.u.{c.name}"], ref["u"][:, k])


def test_a_bad_robot_file_is_refused_with_one_line(tmp_path, capsys):
    bad = tmp_path / "robot.toml"
    bad.write_text(robot.nominal().with_links(2).to_toml()
                   + "\n[task.controller]\nKp = [1.0, 2.0]\n")
    assert build_fmus.main(["--out", str(tmp_path), "--robot", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "controller.Kp: need one number or 8 numbers, got 2" in err
