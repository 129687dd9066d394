"""The users' common actions on the master: parameter overrides (``parameters=``, ``--set``) and
``python -m cosim info``. On the mocks (tests/master_mocks.py), then on the robot's SSP."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest

import cosim
from cosim.__main__ import main as cli
from cosim.info import describe, text
from cosim.recorder import read_csv
from master_mocks import build_mocks, write_ssd

pytestmark = pytest.mark.fmu
H = 0.01


@pytest.fixture(scope="module")
def mocks(tmp_path_factory):
    return build_mocks(tmp_path_factory.mktemp("mocks"))


def system(mocks, folder, name="SystemStructure", k=2.0):
    """Ramp -> Gain -> Int, and a Counter (Integer, String and Boolean parameters)."""
    return write_ssd(folder, {"Ramp": mocks["Ramp"], "Gain": mocks["Gain"],
                              "Int": mocks["Integrator"], "Counter": mocks["Counter"]},
                     ["Ramp.y -> Gain.u", "Gain.y -> Int.u"], stop=0.05, step=H, name=name,
                     parameters={"Gain": {"k": k}, "Counter": {"by": 7}})


# -- overrides ------------------------------------------------------------------------------
def test_simulate_applies_parameters_over_the_variants_sets(mocks, tmp_path):
    ssd = system(mocks, tmp_path)
    r = cosim.simulate(ssd, parameters={"Gain.k": 5.0, "Ramp.b": 2, "Counter.by": 3})
    np.testing.assert_array_equal(r["Gain.y"], 5.0 * r["Ramp.y"])
    np.testing.assert_allclose(r["Ramp.y"], 2.0 * r["time"], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r["Counter.scaled"], 3.0 * r["Counter.n"])
    base = cosim.simulate(ssd)  # the file's own values otherwise
    np.testing.assert_array_equal(base["Gain.y"], 2.0 * base["Ramp.y"])


def test_the_command_line_sets_typed_values_as_an_ssv_gives_them(mocks, tmp_path, capsys):
    ssd = system(mocks, tmp_path)
    out = tmp_path / "out"
    assert cli(["run", str(ssd), "--out", str(out), "--set", "Gain.k=5", "--set",
                "Counter.by=-2", "--set", "Counter.invert=true", "--set", "Counter.prefix= x",
                "--set", "Ramp.b=+25E-1"]) == 0
    data = read_csv(out / "SystemStructure.csv")
    np.testing.assert_array_equal(data["Gain.y"], 5.0 * data["Ramp.y"])
    np.testing.assert_allclose(data["Ramp.y"], 2.5 * data["time"], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(data["Counter.scaled"], -2.0 * data["Counter.n"])
    odd = data["Counter.n"] % 2 == 1
    np.testing.assert_array_equal(data["Counter.odd"], (~odd).astype(float))  # inverted
    # the same values through the API give the same numbers
    r = cosim.simulate(ssd, parameters={"Gain.k": 5.0, "Counter.by": -2, "Counter.invert": True,
                                        "Counter.prefix": " x", "Ramp.b": 2.5})
    for column in ("Gain.y", "Ramp.y", "Counter.scaled", "Counter.odd"):
        np.testing.assert_array_equal(r[column], data[column])


@pytest.mark.parametrize("sets, message", [
    (["Gain.k=abc"], "Gain.k (--set Gain.k): 'abc' is not an xs:double (a decimal or scientific "
                     "number, INF, -INF or NaN), the type of Real variable k"),
    (["Counter.by=2.5"], "Counter.by (--set Counter.by): '2.5' is not an xs:int"),
    (["Counter.invert=yes"], "Counter.invert (--set Counter.invert): 'yes' is not an "
                             "xs:boolean"),
    (["Gain.kk=3"], "Gain: parameter set names 'kk', which is not a variable of"),
    (["Gain.kk=3"], "(--set Gain.kk); nearest: Gain.k"),
    (["Gian.k=3"], "parameter 'Gian.k' (--set): no component 'Gian' in mock; nearest: Gain"),
    (["Gain.u=3"], "Gain.u (--set Gain.u): parameter set gives a value to an input that a "
                   "connection also sets"),
    (["Gain.k"], "--set 'Gain.k': give Component.variable=value"),
    (["Gain.k=1", "Gain.k=2"], "--set Gain.k: given twice"),
])
def test_a_bad_override_is_refused_before_anything_runs(mocks, tmp_path, capsys, sets, message):
    ssd = system(mocks, tmp_path)
    args = [a for s in sets for a in ("--set", s)]
    assert cli(["run", str(ssd), "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_an_api_value_of_the_wrong_type_is_refused_naming_it(mocks, tmp_path):
    ssd = system(mocks, tmp_path)
    with pytest.raises(cosim.SystemDescriptionError, match=re.escape(
            "Gain.k (parameters= Gain.k): '5' (str) is not a value for Real variable k")):
        cosim.simulate(ssd, parameters={"Gain.k": "5"})
    with pytest.raises(cosim.SystemDescriptionError, match="nearest: Counter.by"):
        cosim.simulate(ssd, parameters={"Counter.bye": 3})


# -- info -----------------------------------------------------------------------------------
def test_info_lists_variants_fmus_parameters_per_variant_connections_and_order(
        mocks, tmp_path, capsys):
    system(mocks, tmp_path)
    # a second variant beside it, with parameter sets of its own (write_ssd names them by FMU)
    strong = system(mocks, tmp_path / "s", name="strong", k=9.0).read_text()
    (tmp_path / "strong.ssd").write_text(strong.replace('source="Gain.ssv"', 'source="s/Gain.ssv"')
                                         .replace('source="Counter.ssv"', 'source="s/Counter.ssv"'))
    info = describe(tmp_path)
    assert list(info["variants"]) == ["SystemStructure", "strong"]
    assert info["variants"]["strong"]["stop"] == 0.05
    assert set(info["fmus"]) == {"Ramp", "Gain", "Int", "Counter"}
    k = next(p for p in info["parameters"] if p["name"] == "Gain.k")
    assert k["variants"] == {"SystemStructure": 2.0, "strong": 9.0} and k["type"] == "Real"
    b = next(p for p in info["parameters"] if p["name"] == "Ramp.b")
    assert b["variants"] == {} and b["start"] == 1.0  # the FMU's start value applies
    assert info["connections"] == ["Ramp.y -> Gain.u", "Gain.y -> Int.u"]
    order = info["order"]
    assert order.index("Ramp") < order.index("Gain")
    shown = text(info)
    # name, unit, start, then per variant: the value of its parameter set, "." for none
    assert re.search(r"^  Gain\.k +1 +1\.0 +2\.0 +9\.0$", shown, re.M), shown
    assert re.search(r"^  Ramp\.b +1\.0 +\. +\.$", shown, re.M), shown
    assert "Ramp.y -> Gain.u" in shown and "step order" in shown
    assert cli(["info", str(tmp_path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(info))
    assert cli(["info", str(tmp_path / "strong.ssd")]) == 0
    assert "variants (1):\n  strong" in capsys.readouterr().out
    assert cli(["info", str(tmp_path / "nowhere.ssp")]) == 2
    assert "does not exist" in capsys.readouterr().err


# -- on the robot's SSP ------------------------------------------------------------------------
def test_set_and_parameters_on_the_robot_and_info_of_its_ssp(ssp, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli(["run", str(ssp), "--variant", "fsmc-nominal", "--stop", "0.05", "--out", str(out),
                "--set", "Controller.Ks.th2=6", "--set", "Plant.base.mass=90"]) == 0
    data = read_csv(out / "fsmc-nominal.csv")
    r = cosim.simulate(ssp, variant="fsmc-nominal", stop=0.05,
                       parameters={"Controller.Ks.th2": 6.0, "Plant.base.mass": 90.0})
    base = cosim.simulate(ssp, variant="fsmc-nominal", stop=0.05)
    for column in ("Plant.q.th2", "Controller.u.tau2", "Plant.q.x"):
        np.testing.assert_array_equal(r[column], data[column])
    assert not np.array_equal(r["Controller.u.tau2"], base["Controller.u.tau2"])
    capsys.readouterr()
    assert cli(["info", str(ssp)]) == 0
    shown = capsys.readouterr().out
    assert "fsmc-nominal" in shown and "smc-parametric" in shown
    mass = next(line for line in shown.splitlines() if line.startswith("  Plant.base.mass "))
    assert mass.split()[1:4] == ["kg", "100.0", "100.0"]
    assert "90.0" in mass  # the parametric variants' mass
    assert "step order (gauss-seidel, feedthrough sources first): " in shown
