"""The robot table (spacerobot/robot_table.py): the one lowering both FMU builds share.

For the paper robot (DH), the paper arm as URDF, UR5, Panda (fingers locked) and the 2-joint
planar arm (an unaligned axis), a pinocchio model built from the table alone, after a JSON
round trip, equals ``spacerobot.dynamics.build_model(desc)`` exactly: same joints, placements,
inertias, frames, and the mass matrix bit for bit. A planted change of the table is caught.
"""
from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from spacerobot import robot, robot_table
from spacerobot.dynamics import build_model
from study.example import erd_robot_file, erd_robots

DATA = Path(__file__).resolve().parent.parent / "spacerobot" / "data"
ROBOTS = ["paper", "paper_arm", "planar_arm", "ur5", "panda", "dual_paper", "dual_ur5"]


def load(name: str, folder: Path) -> robot.RobotDescription:
    if name == "paper":
        return robot.nominal()
    if name in ("ur5", "panda", "dual_ur5"):
        if erd_robots() is None:
            pytest.skip("example-robot-data is not installed (pip install '.[test]')")
        if name == "dual_ur5":
            return robot.load(DATA / "dual_ur5.toml")
    if name in ("ur5", "panda"):
        if erd_robots() is None:
            pytest.skip("example-robot-data is not installed (pip install '.[test]')")
        return robot.load(erd_robot_file(folder, name))
    return robot.load(DATA / f"{name}.toml")


@pytest.mark.parametrize("name", ROBOTS)
def test_the_model_of_the_table_is_build_models(tmp_path, name):
    desc = load(name, tmp_path)
    table = json.loads(json.dumps(robot_table.robot_table(desc)))  # plain data, no numpy
    model, frames = robot_table.model_from_table(table, desc.to_parameters())
    reference, ees = build_model(desc)
    assert robot_table._same_model(model, reference) is None
    assert [model.names[j] for j in range(model.njoints)] == list(reference.names)
    assert frames == ees and len(ees) == len(desc.chains())
    assert [model.frames[f].name for f in frames] == [reference.frames[f].name for f in ees]
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, model.nq)
        v = rng.uniform(-1, 1, model.nv)
        np.testing.assert_array_equal(pin.crba(model, model.createData(), q),
                                      pin.crba(reference, reference.createData(), q))
        np.testing.assert_array_equal(pin.rnea(model, model.createData(), q, v, v),
                                      pin.rnea(reference, reference.createData(), q, v, v))
    assert [c[0] for c in table["coordinates"]] == [c.name for c in desc.coordinates()]
    assert [c[0] for c in table["channels"]] == [c.name for c in desc.channels()]
    robot_table.check(desc, table)


@pytest.mark.parametrize("plant", [
    ("axis", lambda t: t["joints"][1].update(axis="RX")),
    ("parent", lambda t: t["joints"][1].update(parent=-1)),
    ("body", lambda t: t["joints"][0]["body"].update(parameters="link2")),
    ("mount rotation", lambda t: t["mounts"][0].update(rotation=[[0.0, -1.0, 0.0], [1.0, 0.0, 0.0],
                                                                 [0.0, 0.0, 1.0]])),
], ids=lambda p: p[0])
@pytest.mark.parametrize("name", ["paper", "planar_arm"])
def test_a_planted_change_of_the_table_is_caught(tmp_path, name, plant):
    desc = load(name, tmp_path)
    table = copy.deepcopy(robot_table.robot_table(desc))
    plant[1](table)
    with pytest.raises(robot_table.TableError, match="does not reproduce"):
        robot_table.check(desc, table)


def test_a_malformed_table_is_refused_naming_robot_element_and_reason():
    table = robot_table.robot_table(robot.load(DATA / "planar_arm.toml"))
    bad = copy.deepcopy(table)
    bad["mounts"][0]["rotation"] = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    with pytest.raises(robot_table.TableError, match=r"planar_arm.urdf: mount 'arm': rotation not a rotation"):
        robot_table.check_table(bad)
    bad = copy.deepcopy(table)
    bad["joints"][1]["kind"] = "helical"
    with pytest.raises(robot_table.TableError, match=r"joint 'elbow': kind 'helical'"):
        robot_table.check_table(bad)
    bad = copy.deepcopy(table)
    bad["end_effectors"][0]["name"] = "my hand"
    with pytest.raises(robot_table.TableError, match=r"name 'my hand': the table's names must be"):
        robot_table.check_table(bad)
    bad = copy.deepcopy(table)
    bad["joints"][0]["parent"] = 1
    with pytest.raises(robot_table.TableError, match=r"joint 'shoulder': parent 1 is not an earlier"):
        robot_table.check_table(bad)


def test_a_joint_kind_the_table_has_no_word_for_is_refused():
    desc = robot.load(DATA / "planar_arm.toml")
    joints = (dataclasses.replace(desc.arm.joints[0], kind="helical"),) + desc.arm.joints[1:]
    odd = dataclasses.replace(desc, arm=dataclasses.replace(desc.arm, joints=joints))
    with pytest.raises(robot_table.TableError,
                       match=r"planar_arm.urdf: joint 'shoulder': kind 'helical' is not in the robot table"):
        robot_table.robot_table(odd)


def test_the_line_format_holds_every_number_exactly():
    table = robot_table.robot_table(robot.load(DATA / "planar_arm.toml"))
    text = robot_table.to_text(table)
    elbow = next(line.split() for line in text.splitlines() if line.startswith("joint elbow"))
    assert elbow[4:8] == ["U", "0000000000000000", "0000000000000000", "bff0000000000000"]
    assert elbow[8] == "0"  # axis (0, 0, -1), parent: the shoulder
    lower = np.frombuffer(bytes.fromhex(elbow[-2]), dtype=">f8")[0]
    assert lower == -2.0
    assert text.splitlines()[0] == f"robot-table {robot_table.FORMAT}"
