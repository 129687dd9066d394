"""Units and descriptions of every FMU parameter (what the modelDescription declares) against a
table written here from the physics: a wrong unit in a block's parameters() table
(spacerobot.config, spacerobot.robot) reaches every importing tool."""
from __future__ import annotations

import re

import pytest

from spacerobot import config as cfg

DOCS = {p.name: (p.unit, p.description)
        for config in (cfg.PlantConfig(), cfg.ControllerConfig(), cfg.TrajectoryConfig(),
                       cfg.DisturbanceConfig())
        for p in config.parameters()}
NAMES = list(DOCS)
LINEAR, ANGULAR = ("x", "y", "z"), ("phi", "theta", "psi", "th1", "th2", "th3")

#: (pattern, unit, words the description must contain)
TABLE = [
    (r"^(model\.)?(base|link\d)\.mass$", "kg", ["Mass"]),
    (r"^(model\.)?base\.I(xx|yy|zz|xy|xz|yz)$", "kg.m2", ["base body frame"]),
    (r"^(model\.)?link(\d)\.I(xx|yy|zz|xy|xz|yz)$", "kg.m2", ["DH frame"]),
    (r"^(model\.)?base\.mount_[xyz]$", "m", ["mount", "base body frame"]),
    (r"^(model\.)?link\d\.com_[xyz]$", "m", ["CoM", "DH frame"]),
    (r"^(model\.)?link\d\.dh_alpha$", "rad", ["twist"]),
    (r"^(model\.)?link\d\.dh_l$", "m", ["length"]),
    (r"^(model\.)?link\d\.dh_d$", "m", ["offset"]),
    (r"^(q0|q_start|q_end)\.(x|y|z)$", "m", []),
    (r"^(q0|q_start|q_end)\.(phi|theta|psi|th\d)$", "rad", []),
    (r"^qd0\.(x|y|z)$", "m/s", ["rate"]),
    (r"^qd0\.(phi|theta|psi|th\d)$", "rad/s", ["rate"]),
    (r"^Kp\.", "1/s", ["Kp"]), (r"^Ki\.", "1/s2", ["Ki"]), (r"^Ks\.", "1/s", ["Ks"]),
    (r"^G\.", "1/s2", ["G"]),
    (r"^fuzzy\.(input_range|width)$", "1/s", ["input"]),
    (r"^fuzzy\.output_range$", "1", ["output"]),
    (r"^boundary_layer$", "1/s", ["BLSMC", "phi"]),
    (r"^nonlinear_fuzzy\.(NL|NM|NS|Z|PS|PM|PL)$", "1", ["NFSMC", "singleton"]),
    (r"^supertwisting\.lambda$", "1", ["STSMC", "lambda"]),
    (r"^supertwisting\.alpha$", "1/s", ["STSMC", "alpha"]),
    (r"^amplitude\.force_[xyz]$", "N", ["amplitude", "force"]),
    (r"^amplitude\.(torque_[xyz]|tau\d)$", "N.m", ["amplitude", "torque"]),
    (r"^omega\.", "rad/s", ["omega"]), (r"^phase\.", "rad", ["phase"]),
    (r"^(max_step|t0|tf)$", "s", []),
    (r"^mode$", "", ["FSMC", "SMC"]), (r"^enabled$", "", ["false"]), (r"^gain$", "1", ["-1"]),
]


@pytest.mark.parametrize("name", NAMES)
def test_unit_and_description(name):
    rows = [(unit, words) for pattern, unit, words in TABLE if re.search(pattern, name)]
    assert len(rows) == 1, (name, rows)
    unit, words = rows[0]
    got_unit, text = DOCS[name]
    assert got_unit == unit, (name, got_unit)
    for word in words:
        assert word in text, (name, text)
    if name.startswith("model."):
        assert text.startswith("Controller nominal model: "), text
    body = re.match(r"^(model\.)?(base|link(\d))\.", name)
    if body and body.group(3) and "frame" in text:
        assert f"DH frame {body.group(3)}" in text, text     # link i's own frame
    coordinate = name.split(".")[-1]
    if coordinate in LINEAR + ANGULAR and "." in name and not body:
        i = cfg.COORDINATES.index(coordinate)
        assert cfg.COORDINATE_MEANING[i] in text, (name, text)


def test_descriptions_are_distinct():
    texts = [DOCS[n][1] for n in NAMES]
    assert len(set(texts)) == len(texts)
