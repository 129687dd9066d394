"""The robot description: Table 2/3 values, validation messages, parameter round trip."""
import math

import pytest

from spacerobot import robot
from spacerobot.robot import ParameterError


def test_nominal_matches_tables_2_and_3():
    d = robot.nominal()
    assert d.base.mass == 100 and d.base.inertia == (30, 30, 30)
    assert [l.body.mass for l in d.links] == [8, 10, 10]
    assert d.links[0].body.inertia == (0.2, 0.0064, 0.2)
    assert [l.dh.alpha for l in d.links] == [math.pi / 2, 0, 0]
    assert [l.dh.l for l in d.links] == [0.5, 1, 1]
    assert [l.dh.d for l in d.links] == [0.5, 0, 0]
    assert d.mount == (0, 0, 0.5)
    assert d.total_mass == 128


def test_parametric_change_is_section_5():
    d = robot.parametric_change()
    assert d.base.mass == 90 and d.base.inertia == (27, 27, 27)
    assert d.links[2].body.mass == 11 and d.links[2].body.inertia == (0.0088, 0.88, 0.88)
    assert d.links[0] == robot.nominal().links[0]


def test_parameters_round_trip():
    d = robot.nominal()
    assert robot.RobotDescription.from_parameters(d.to_parameters()) == d


@pytest.mark.parametrize("field, value, message", [
    ("base.mass", -1.0, "base.mass = -1.0: must be > 0 kg"),
    ("link2.mass", 0.0, "link2.mass = 0.0: must be > 0 kg"),
    ("link1.Ixx", float("nan"), "link1.Ixx = nan: must be a finite number"),
    ("base.Izz", -3.0, "not positive definite"),
    ("link3.Ixx", 2.0, "triangle inequality"),
    ("link2.Ixy", 0.9, "not positive definite"),
    ("link1.com_x", float("inf"), "link1.com_x = inf"),
    ("link2.dh_alpha", float("nan"), "link2.dh_alpha = nan"),
])
def test_invalid_parameters_name_the_field(field, value, message):
    params = robot.nominal().to_parameters()
    params[field] = value
    with pytest.raises(ParameterError, match=message):
        robot.RobotDescription.from_parameters(params)


def test_every_parameter_has_unit_and_description():
    for p in robot.nominal().parameters():
        assert p.unit and p.description, p.name


@pytest.mark.parametrize("n", [1, 2, 4, 6])
def test_any_number_of_links_round_trips(n):
    """A description of n links comes back as n links (the count is read from the names)."""
    d = robot.nominal().with_links(n)
    back = robot.RobotDescription.from_parameters(d.to_parameters())
    assert back == d and back.n_joints == n
    assert [c.name for c in d.coordinates()][6:] == [f"th{i}" for i in range(1, n + 1)]


def test_load_reports_missing_field(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text("[base]\nmass = 1.0\n")
    with pytest.raises(ParameterError, match="base.inertia: missing"):
        robot.load(path)
