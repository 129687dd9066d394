"""Hostile robot files and URDFs: each is refused with one message naming the file, the element
and the reason (never a traceback, never a value coerced into a wrong robot).

Table-driven: each case spoils the paper's robot file (or its arm as URDF) in one way; the test
loads it (``spacerobot.robot.load``) and builds it (``build_fmus.py``: exit 2, one line).
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from fmus import build as build_fmus
from spacerobot import robot
from spacerobot.parameters import ParameterError

DATA = Path(robot.__file__).resolve().parent / "data"
PAPER = (DATA / "robot.toml").read_text()
URDF = (DATA / "paper_arm.urdf").read_text()
URDF_ROBOT = ('[base]\nmass = 100.0\ninertia = [30.0, 30.0, 30.0]\nmount = [0.0, 0.0, 0.5]\n\n'
              '[arm]\nurdf = "arm.urdf"\n')

#: (id, old text of robot.toml, new text, expected message)
TOML_CASES = [
    ("mass true", "mass = 100.0", "mass = true", r"base.mass = True: must be a number"),
    ("mass text", "mass = 100.0", 'mass = "abc"', r"base.mass = 'abc': must be a number"),
    ("inertia short", "inertia = [30.0, 30.0, 30.0]", "inertia = [30.0, 30.0]",
     r"base.inertia = \[30.0, 30.0\]: must be a list of 3 numbers"),
    ("inertia text", "inertia = [30.0, 30.0, 30.0]", 'inertia = "big"',
     r"base.inertia = 'big': must be a list of 3 numbers"),
    ("mount long", "mount = [0.0, 0.0, 0.5]", "mount = [0.0, 0.0, 0.5, 1.0]",
     r"base.mount = .*: must be a list of 3 numbers"),
    ("mount nan", "mount = [0.0, 0.0, 0.5]", "mount = [0.0, 0.0, nan]",
     r"base.mount_z = nan: must be a finite number"),
    ("zero mass", "mass = 8.0", "mass = 0.0", r"link1.mass = 0.0: must be > 0 kg"),
    ("negative mass", "mass = 10.0", "mass = -10.0", r"link2.mass = -10.0: must be > 0 kg"),
    ("inertia not positive definite", "inertia = [0.2, 0.0064, 0.2]", "inertia = [0.2, -0.0064, 0.2]",
     r"link1.inertia = .*not positive definite"),
    ("triangle inequality", "inertia = [0.2, 0.0064, 0.2]", "inertia = [0.01, 0.01, 0.2]",
     r"link1.inertia = .*triangle inequality"),
    ("com missing", "com = [-0.5, -0.25, 0.0]", "", r"links\[0\].com: missing"),
    ("dh text", "dh = { alpha = 0.0, l = 1.0, d = 0.0 }", 'dh = { alpha = 0.0, l = "one", d = 0.0 }',
     r"links\[1\].dh.l = 'one': must be a number"),
    ("dh missing", "dh = { alpha = 0.0, l = 1.0, d = 0.0 }", "", r"links\[1\].dh: must be a table"),
    ("unknown section", "[base]", "[bass]\nx = 1\n\n[base]", r"unknown section \[bass\]"),
    ("no arm", None, "[base]\nmass = 1.0\ninertia = [1.0, 1.0, 1.0]\nmount = [0.0, 0.0, 0.0]\n",
     r"no arm: give \[\[links\]\] DH rows"),
    ("not toml", None, "[base\nmass = 1", r"not a readable robot file"),
    ("links text", None, 'links = "three"\n[base]\nmass = 1.0\ninertia = [1.0, 1.0, 1.0]\n'
     'mount = [0.0, 0.0, 0.0]\n', r"links = 'three': must be one or more \[\[links\]\] tables"),
    ("unknown base key", "mass = 100.0", "mass = 100.0\ncolour = 1",
     r"base: unknown key 'colour' \(allowed: mass, inertia, products, mount\)"),
    ("unknown link key", "mass = 8.0", "mass = 8.0\nlenght = 1.0",
     r"links\[0\]: unknown key 'lenght'"),
    ("task vector length", "amplitude = [0.1, 0.01, 0.02, 0.4, 0.3, 0.2, 0.1, 0.108, -0.1]",
     "amplitude = [0.1, 0.01]", r"disturbance.amplitude: need one number or 9 numbers, got 2"),
]

#: (id, old text of paper_arm.urdf, new text, expected message)
URDF_CASES = [
    ("joint named like a base coordinate", 'joint name="th2"', 'joint name="x"',
     r"joint 'x': same name as a base coordinate"),
    ("two joints of one name", 'joint name="th2"', 'joint name="th1"',
     r"not a URDF pinocchio can read|joint 'th1': same name as another joint"),
    ("joint name with a comma", 'joint name="th2"', 'joint name="a,b"',
     r"joint 'a,b': not a usable name"),
    ("joint name with a space", 'joint name="th2"', 'joint name="elbow joint"',
     r"joint 'elbow joint': not a usable name"),
    ("mimic", '<joint name="th2" type="revolute">', '<joint name="th2" type="revolute">\n'
     '    <mimic joint="th1"/>', r"joint 'th2' is a mimic joint"),
    ("floating", '<joint name="th1" type="revolute">', '<joint name="th1" type="floating">',
     r"th1.*not supported"),
    ("entity bomb", "<robot", '<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>\n'
     "<robot", r"a URDF with a DTD or entities is refused"),
    ("external entity", "<robot", '<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n<robot',
     r"a URDF with a DTD or entities is refused"),
    ("not XML", "</robot>", "<robot", r"not well-formed XML"),
    ("not a robot", "<robot", "<robt", r"not well-formed XML|root element is <robt>"),
    ("zero mass", None, "MASS0", r"<link> of joint 'th1' \(\[arm\]\).mass = 0.0: must be > 0 kg"),
    ("loop", "</robot>", '<joint name="closing" type="revolute"><parent link="base_link"/>'
     '<child link="link2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" '
     'velocity="1"/></joint></robot>', r"link 'link2' is the child of joints"),
]


def _case_file(tmp_path: Path, old, new, text: str, name: str) -> Path:
    if old is None:
        out = new
    else:
        assert old in text, old
        out = text.replace(old, new, 1)
    path = tmp_path / name
    path.write_text(out)
    return path


def _refused(path: Path, message: str, tmp_path: Path, capsys) -> None:
    """``robot.load`` raises naming the file (the mechanics; a [task] is checked by the build
    against the blocks' configurations), and ``build_fmus.py`` exits 2 with one line."""
    if not message.startswith(("trajectory.", "disturbance.")):
        with pytest.raises(ParameterError, match=message) as info:
            robot.load(path)
        assert str(info.value).startswith(str(path)), info.value
    assert build_fmus.main(["--out", str(tmp_path / "out"), "--robot", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and re.search(message, err), err


@pytest.mark.parametrize("old, new, message", [c[1:] for c in TOML_CASES],
                         ids=[c[0] for c in TOML_CASES])
def test_a_bad_robot_file_is_refused_with_one_message(tmp_path, capsys, old, new, message):
    _refused(_case_file(tmp_path, old, new, PAPER, "robot.toml"), message, tmp_path, capsys)


@pytest.mark.parametrize("old, new, message", [c[1:] for c in URDF_CASES],
                         ids=[c[0] for c in URDF_CASES])
def test_a_bad_urdf_is_refused_with_one_message(tmp_path, capsys, old, new, message):
    if new == "MASS0":
        (tmp_path / "arm.urdf").write_text(re.sub(r'<mass value="[^"]*"', '<mass value="0.0"',
                                                  URDF, count=2))
    else:
        _case_file(tmp_path, old, new, URDF, "arm.urdf")
    path = tmp_path / "robot.toml"
    path.write_text(URDF_ROBOT)
    _refused(path, message, tmp_path, capsys)


def test_a_missing_urdf_is_named_as_missing(tmp_path, capsys):
    path = tmp_path / "robot.toml"
    path.write_text(URDF_ROBOT)
    _refused(path, r"arm.urdf: no such URDF file", tmp_path, capsys)


def test_the_default_manoeuvre_lies_inside_the_joint_limits_and_is_said(tmp_path, capsys):
    """No q_start/q_end in [task]: every joint moves from 0 by 0.5, clamped into its limits
    (th2's upper limit 0.2: it moves down to -0.5; th3's range [0, 0.02]: up to 0.02), and the
    build says which joints were moved."""
    from spacerobot import config as cfg
    urdf = re.sub(r'(<joint name="th2".*?<limit lower=")[^"]*(" upper=")[^"]*"',
                  r'\g<1>-3.141592653589793\g<2>0.2"', URDF, count=1, flags=re.S)
    urdf = re.sub(r'(<joint name="th3".*?<limit lower=")[^"]*(" upper=")[^"]*"',
                  r'\g<1>0.0\g<2>0.02"', urdf, count=1, flags=re.S)
    (tmp_path / "arm.urdf").write_text(urdf)
    path = tmp_path / "robot.toml"
    path.write_text(URDF_ROBOT)
    desc = robot.load(path)
    start, end, notes = cfg.default_manoeuvre(desc)
    assert list(end[6:]) == [0.5, -0.5, 0.02] and list(start[6:]) == [0.0, 0.0, 0.0]
    assert [n.split()[0] for n in notes] == ["th2", "th3"]
    assert list(cfg.TrajectoryConfig(robot=desc).q_end) == list(end)
    assert build_fmus.main(["--out", str(tmp_path / "out"), "--robot", str(path)]) == 0
    assert "moves these joints inside their limits: th2 0 -> -0.5 rad" in capsys.readouterr().out
