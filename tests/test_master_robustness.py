"""The master against a careless or hostile user: every bad input is refused with one clear
line and an exit status, never a traceback, a hang or a wrong result filed as success.

Table-driven, by category. Each case asserts the exit status, the message (first line of
stderr) and the files left in the output folder. Inputs refused before anything runs are
tried in this process (``cosim.__main__.main``); runs that load FMUs and may crash the host
(damaged FMUs, disk full, signals, two runs at once) run in child processes with a private
TMPDIR, which must be empty afterwards (FMUs freed, extraction folders removed).

Exit statuses (cosim/__main__.py): 0 ok, 1 the run failed (rows kept, sidecar says why), 2
refused before running, 130 Ctrl-C, 143 SIGTERM.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.__main__ import main as cli
from cosim.recorder import read_csv
from master_mocks import build_mocks, write_ssd

pytestmark = pytest.mark.fmu
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def mocks(tmp_path_factory):
    return build_mocks(tmp_path_factory.mktemp("mocks"))


def base_system(folder: Path, mocks, stop: float = 0.05, step: float = 0.01) -> Path:
    """Ramp -> Gain -> Int and Counter -> Sink, with Real, Integer, Boolean and String
    parameters in .ssv files beside the SSD."""
    return write_ssd(folder, {"Ramp": mocks["Ramp"], "Gain": mocks["Gain"],
                              "Int": mocks["Integrator"], "Counter": mocks["Counter"],
                              "Sink": mocks["Sink"]},
                     ["Ramp.y -> Gain.u", "Gain.y -> Int.u", "Counter.n -> Sink.n",
                      "Counter.odd -> Sink.odd", "Counter.label -> Sink.label"],
                     stop=stop, step=step,
                     parameters={"Gain": {"k": 2.0}, "Counter": {"by": 7, "prefix": "n=",
                                                                 "invert": False}})


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, 1))


def files_left(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir()) if out.exists() else []


# -- 1. parameter sets (.ssv), strictly against SSP 1.0 -------------------------------------
P = '<ssv:Parameter name="{}">'
DOUBLE = "attribute 'value': '{}' is not a valid value of the atomic type 'xs:double'"
SSV_CASES = [  # (id, file, old, new, message)
    ("boolean yes", "Counter", 'value="false"', 'value="yes"',
     r"Counter\.ssv:2: ssv:Parameter name='invert': Element 'ssv:Boolean', attribute 'value': "
     r"'yes' is not a valid value of the atomic type 'xs:boolean'"),
    ("boolean True", "Counter", 'value="false"', 'value="True"',
     "'True' is not a valid value of the atomic type 'xs:boolean'"),
    ("boolean empty", "Counter", 'value="false"', 'value=""',
     "'' is not a valid value of the atomic type 'xs:boolean'"),
    ("boolean for a real", "Gain", '<ssv:Real value="2.0"/>', '<ssv:Boolean value="true"/>',
     r"Gain\.k \(.*Gain\.ssv \(k\)\): ssv:Boolean given for Real variable k"),
    ("integer for a real", "Gain", '<ssv:Real value="2.0"/>', '<ssv:Integer value="2"/>',
     "ssv:Integer given for Real variable k"),
    ("string for a real", "Gain", '<ssv:Real value="2.0"/>', '<ssv:String value="2.0"/>',
     "ssv:String given for Real variable k"),
    ("real for an integer", "Counter", '<ssv:Integer value="7"/>', '<ssv:Real value="7.0"/>',
     r"Counter\.by .*: ssv:Real given for Integer variable by"),
    ("real for a boolean", "Counter", '<ssv:Boolean value="false"/>', '<ssv:Real value="0"/>',
     "ssv:Real given for Boolean variable invert"),
    ("boolean for a string", "Counter", '<ssv:String value="n="/>',
     '<ssv:Boolean value="true"/>', "ssv:Boolean given for String variable prefix"),
    ("non-numeric real", "Gain", 'value="2.0"', 'value="two"',
     r"Gain\.ssv:2: ssv:Parameter name='k': Element 'ssv:Real', attribute 'value': 'two' is not "
     r"a valid value of the atomic type 'xs:double'"),
    ("decimal comma", "Gain", 'value="2.0"', 'value="2,5"', DOUBLE.format("2,5")),
    ("python underscores", "Gain", 'value="2.0"', 'value="1_000"', DOUBLE.format("1_000")),
    ("lowercase inf", "Gain", 'value="2.0"', 'value="inf"', DOUBLE.format("inf")),
    ("python infinity", "Gain", 'value="2.0"', 'value="Infinity"', DOUBLE.format("Infinity")),
    ("hex float", "Gain", 'value="2.0"', 'value="0x1p1"', DOUBLE.format("0x1p1")),
    ("empty real", "Gain", 'value="2.0"', 'value=""', DOUBLE.format("")),
    ("fractional integer", "Counter", 'value="7"', 'value="7.5"',
     r"name='by': Element 'ssv:Integer', attribute 'value': '7\.5' is not a valid value of the "
     r"atomic type 'xs:int'"),
    ("huge integer", "Counter", 'value="7"', 'value="99999999999"',
     "'99999999999' is not a valid value of the atomic type 'xs:int'"),
    ("integer with exponent", "Counter", 'value="7"', 'value="7e0"',
     "'7e0' is not a valid value of the atomic type 'xs:int'"),
    ("value attribute missing", "Gain", '<ssv:Real value="2.0"/>', "<ssv:Real/>",
     "name='k': Element 'ssv:Real': The attribute 'value' is required but missing"),
    ("name attribute missing", "Gain", P.format("k"), "<ssv:Parameter>",
     "Element 'ssv:Parameter': The attribute 'name' is required but missing"),
    ("no value element", "Gain", '<ssv:Real value="2.0"/>', "",
     r"name='k': Element 'ssv:Parameter': Missing child element\(s\)\. Expected is one of "
     r"\( ssv:Real, ssv:Integer, ssv:Boolean, ssv:String, ssv:Enumeration, ssv:Binary \)"),
    ("two value elements", "Gain", '<ssv:Real value="2.0"/>',
     '<ssv:Real value="2.0"/><ssv:Real value="3.0"/>',
     "name='k': Element 'ssv:Real': This element is not expected"),
    ("binary value", "Gain", '<ssv:Real value="2.0"/>', '<ssv:Binary value="00"/>',
     "value element ssv:Binary is not supported"),
    ("unknown value type", "Gain", '<ssv:Real value="2.0"/>', '<ssv:Complex value="1"/>',
     "name='k': Element 'ssv:Complex': This element is not expected"),
    ("given twice", "Gain", "</ssv:Parameters>",
     '<ssv:Parameter name="k"><ssv:Real value="3.0"/></ssv:Parameter></ssv:Parameters>',
     "name='k': given twice in one parameter set"),
    ("unknown parameter", "Gain", P.format("k"), P.format("gain"),
     "Gain: parameter set names 'gain', which is not a variable of"),
    ("value for a connected input", "Gain", P.format("k"), P.format("u"),
     r"Gain\.u .*: parameter set gives a value to an input that a connection also sets"),
    ("value for an output", "Gain", P.format("k"), P.format("y"),
     "Gain.y .*parameter set gives a value to a continuous output, which cannot be set"),
    ("value with a wrong unit", "Gain", '<ssv:Real value="2.0"/>',
     '<ssv:Real value="2.0" unit="rad"/>', r"Gain\.k .*: the value's unit is 'rad', the FMU's "
                                          "is '1'"),
    ("version 2.0", "Gain", 'version="1.0" name=', 'version="2.0" name=',
     r"ssv:ParameterSet name='Gain': .*attribute 'version': \[facet 'pattern'\] The value "
     r"'2\.0' is not accepted"),
    ("version 1.1", "Gain", 'version="1.0" name=', 'version="1.1" name=',  # the schema's 1.x
     "ssv:ParameterSet name='Gain': version='1.1'; this reader implements SSP 1.0"),
    ("version missing", "Gain", 'version="1.0" name=', "name=",
     "ssv:ParameterSet name='Gain': Element 'ssv:ParameterSet': The attribute 'version' is "
     "required but missing"),
    ("wrong root element", "Gain", "ssv:ParameterSet", "ssv:ParameterValues",
     "not well-formed XML"),  # the opening tag changes, the closing one does not
    ("truncated file", "Gain", "</ssv:Parameters>", "</ssv:Para",
     r"Gain\.ssv: not well-formed XML: .*line 2"),
]


@pytest.mark.parametrize("name, comp, old, new, message", SSV_CASES,
                         ids=[c[0] for c in SSV_CASES])
def test_a_bad_parameter_set_is_refused_naming_file_element_and_attribute(
        mocks, tmp_path, capsys, name, comp, old, new, message):
    ssd = base_system(tmp_path / "system", mocks)
    edit(ssd.parent / f"{comp}.ssv", old, new)
    out = tmp_path / "out"
    assert cli(["run", str(ssd), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: invalid system description:\n  "), err
    assert re.search(message, err), err
    assert "Traceback" not in err and files_left(out) == []


SSV_FILE_CASES = [  # (id, how the file is spoiled, message)
    ("empty file", lambda p: p.write_text(""), r"Gain\.ssv: not well-formed XML: no element"),
    ("random bytes", lambda p: p.write_bytes(bytes(range(256)) * 4),
     r"Gain\.ssv: not well-formed XML"),
    ("missing file", lambda p: p.unlink(), "component Gain: parameter set 'Gain.ssv' not found"),
    ("a folder", lambda p: (p.unlink(), p.mkdir()),
     "component Gain: parameter set 'Gain.ssv' not found"),
    ("entity expansion bomb", lambda p: p.write_text(
        '<?xml version="1.0"?><!DOCTYPE b [<!ENTITY a "aaaaaaaaaa">'
        + "".join(f'<!ENTITY a{i + 1} "{("&a%s;" % (i or "")) * 10}">' for i in range(8))
        + ']><b>&a8;</b>'), r"Gain\.ssv: not well-formed XML: limit on input amplification"),
    ("external entity", lambda p: p.write_text(
        '<?xml version="1.0"?><!DOCTYPE b [<!ENTITY x SYSTEM "file:///etc/passwd">]><b>&x;</b>'),
     r"Gain\.ssv: not well-formed XML: undefined entity"),
    ("root not a parameter set", lambda p: p.write_text(
        '<a xmlns="http://ssp-standard.org/SSP1/SystemStructureParameterValues"/>'),
     r"Gain\.ssv:1: ssv:a: Element 'ssv:a': No matching global declaration available for the "
     "validation root"),
]


@pytest.mark.parametrize("name, spoil, message", SSV_FILE_CASES,
                         ids=[c[0] for c in SSV_FILE_CASES])
def test_a_malformed_or_missing_parameter_file_is_refused(mocks, tmp_path, capsys, name,
                                                          spoil, message):
    ssd = base_system(tmp_path / "system", mocks)
    spoil(ssd.parent / "Gain.ssv")
    assert cli(["run", str(ssd), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and "Traceback" not in err, err
    assert files_left(tmp_path / "out") == []


LEGAL_SSV = [  # values SSP 1.0 allows, which must not be refused (id, comp, old, new, check)
    ("boolean 1", "Counter", 'value="false"', 'value="1"', ("Counter", "invert", True)),
    ("boolean 0", "Counter", 'value="false"', 'value="0"', ("Counter", "invert", False)),
    ("spaces around a real", "Gain", 'value="2.0"', 'value=" 2.5 "', ("Gain", "k", 2.5)),
    ("exponent and sign", "Gain", 'value="2.0"', 'value="+25E-1"', ("Gain", "k", 2.5)),
    ("leading dot", "Gain", 'value="2.0"', 'value=".5"', ("Gain", "k", 0.5)),
    ("integer with sign", "Counter", 'value="7"', 'value="-7"', ("Counter", "by", -7)),
    ("string with spaces kept", "Counter", 'value="n="', 'value=" n = "',
     ("Counter", "prefix", " n = ")),
    ("unit equal to the FMU's", "Gain", '<ssv:Real value="2.0"/>',
     '<ssv:Real value="2.0" unit="1"/>', ("Gain", "k", 2.0)),
]


@pytest.mark.parametrize("name, comp, old, new, check", LEGAL_SSV,
                         ids=[c[0] for c in LEGAL_SSV])
def test_legal_parameter_values_are_accepted(mocks, tmp_path, name, comp, old, new, check):
    ssd = base_system(tmp_path / "system", mocks)
    edit(ssd.parent / f"{comp}.ssv", old, new)
    system = cosim.read_system_description(ssd)
    component, variable, value = check
    got = system.components[component].parameters[variable]
    assert got == value and type(got) is type(value)
    cosim.CoSimulation(system).run(recorder=cosim.MemoryRecorder())


def test_a_nan_or_infinite_parameter_is_caught_at_the_output_it_spoils(mocks, tmp_path, capsys):
    # xs:double allows NaN and INF; the Gain passes them on, the master refuses the output
    for text in ("NaN", "INF", "-INF"):
        ssd = base_system(tmp_path / text, mocks)
        edit(ssd.parent / "Gain.ssv", 'value="2.0"', f'value="{text}"')
        assert cli(["run", str(ssd), "--out", str(tmp_path / text / "out")]) == 1
        first = capsys.readouterr().err.splitlines()[0]
        assert re.fullmatch(r"simulation failed: Gain: output y = (nan|inf|-inf) at t = 0 s is "
                            r"not finite \(fmi2GetReal\); FMU log:", first), first


def test_the_schemas_are_the_standards_files_unchanged():
    # cosim/schemas/README.md lists the SHA-256 of each file as published in SSP10.zip
    import hashlib
    folder = ROOT / "cosim" / "schemas"
    listed = re.findall(r"\| `(\S+\.xsd)` \| `([0-9a-f]{64})` \|",
                        (folder / "README.md").read_text())
    assert sorted(name for name, _ in listed) == sorted(p.name for p in folder.glob("*.xsd"))
    for name, digest in listed:
        assert hashlib.sha256((folder / name).read_bytes()).hexdigest() == digest, name
        assert "Modelica Association Project \"SSP\"" in (folder / name).read_text()


# -- 2. system structure (.ssd), strictly ---------------------------------------------------
SSD_CASES = [  # (id, old, new, message)
    ("non-numeric stopTime", 'stopTime="0.05"', 'stopTime="soon"',
     "Element 'ssd:DefaultExperiment', attribute 'stopTime': 'soon' is not a valid value of the "
     "atomic type 'xs:double'"),
    ("NaN stopTime", 'stopTime="0.05"', 'stopTime="NaN"',
     "stopTime='NaN' must be a finite number"),
    ("INF stopTime", 'stopTime="0.05"', 'stopTime="INF"', "stopTime='INF' must be a finite"),
    ("stop before start", 'startTime="0.0"', 'startTime="1.0"',
     "stopTime=0.05 must be > startTime=1.0"),
    ("non-numeric step", 'baseStepSize="0.01"', 'baseStepSize="fine"',
     "osp:FixedStepAlgorithm: baseStepSize='fine' is not an xs:double"),
    ("zero step", 'baseStepSize="0.01"', 'baseStepSize="0"',
     "baseStepSize='0' must be a finite number > 0"),
    ("negative step", 'baseStepSize="0.01"', 'baseStepSize="-0.01"',
     "baseStepSize='-0.01' must be a finite number > 0"),
    ("step missing", 'baseStepSize="0.01"', "", "required attribute baseStepSize is missing"),
    ("version 1.1", 'version="1.0" name="SystemStructure"', 'version="1.1" name="Sys"',
     "version='1.1'; this reader implements SSP 1.0"),
    ("version missing", 'version="1.0" name="SystemStructure"', 'name="Sys"',
     "ssd:SystemStructureDescription name='Sys': Element 'ssd:SystemStructureDescription': The "
     "attribute 'version' is required but missing"),
    ("component without source", 'name="Gain" source=', 'name="Gain" data-source=',
     "ssd:Component name='Gain': Element 'ssd:Component': The attribute 'source' is required "
     "but missing"),
    ("an SSP as a component", 'type="application/x-fmu-sharedlibrary"',
     'type="application/x-ssp-package"',
     "ssd:Component name='Ramp': type='application/x-ssp-package'; this master runs FMUs"),
    ("model exchange", 'name="Gain" source="', 'name="Gain" implementation="ModelExchange" '
     'source="', "implementation='ModelExchange'; this master runs co-simulation"),
    ("unknown connector kind", 'name="u" kind="input"', 'name="u" kind="sideways"',
     "ssd:Connector name='u': Element 'ssd:Connector', attribute 'kind': [facet 'enumeration'] "
     "The value 'sideways' is not an element of the set"),
    ("connector type unlike the FMU's", 'name="label_length" kind="output"><ssc:Integer/>',
     'name="label_length" kind="output"><ssc:Real/>',
     "Sink.label_length: the SSD says output Real, the FMU says output Integer"),
    ("connector twice", '<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>',
     '<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>' * 2,
     "component Gain: connector 'u' defined twice"),
    ("connection without end connector", 'endElement="Gain" endConnector="u"',
     'endElement="Gain"', "Element 'ssd:Connection': The attribute 'endConnector' is required "
                          "but missing"),
    ("connection to a system connector", 'startElement="Ramp" startConnector="y"',
     'startConnector="y"', "without startElement/endElement: system connectors are not"),
    ("unit conversion on a connection", 'endConnector="u"/>',
     'endConnector="u"><ssc:LinearTransformation factor="2"/></ssd:Connection>',
     "element ssc:LinearTransformation is not supported by this master"),
    ("nested system", "<ssd:Elements>",
     '<ssd:Elements><ssd:System name="inner"/>', "element ssd:System is not supported"),
    ("parameter binding with prefix", '<ssd:ParameterBinding source="Gain.ssv"/>',
     '<ssd:ParameterBinding source="Gain.ssv" prefix="x."/>', "prefix='x.' is not supported"),
    ("parameter mapping", '<ssd:ParameterBinding source="Gain.ssv"/>',
     '<ssd:ParameterBinding source="Gain.ssv"><ssd:ParameterMapping source="m.ssm"/>'
     "</ssd:ParameterBinding>", "ssd:ParameterMapping is not supported"),
    ("unknown component", 'startElement="Ramp"', 'startElement="Rampe"',
     "unknown start element 'Rampe'"),
    ("input with two sources", 'startElement="Counter" startConnector="n" endElement="Sink" '
     'endConnector="n"', 'startElement="Counter" startConnector="n" endElement="Sink" '
                         'endConnector="n"/><ssd:Connection startElement="Counter" '
                         'startConnector="n" endElement="Sink" endConnector="n"',
     "input Sink.n has two sources"),
    ("output into output", 'endElement="Int" endConnector="u"',
     'endElement="Int" endConnector="x"', "Int.x is an output, a connection end must be"),
    ("Integer into Real", 'startElement="Gain" startConnector="y"',
     'startElement="Counter" startConnector="n"', "connects Integer to Real"),
    ("truncated", "</ssd:SystemStructureDescription>", "</ssd:System",
     "SystemStructure.ssd: not well-formed XML: unclosed token"),
]


@pytest.mark.parametrize("name, old, new, message", SSD_CASES, ids=[c[0] for c in SSD_CASES])
def test_a_bad_system_structure_is_refused_naming_the_element(mocks, tmp_path, capsys, name,
                                                              old, new, message):
    ssd = base_system(tmp_path / "system", mocks)
    edit(ssd, old, new)
    out = tmp_path / "out"
    assert cli(["run", str(ssd), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: invalid system description:"), err
    assert message in err, err
    assert "Traceback" not in err and files_left(out) == []


# -- 3. archives and FMUs that are not what they claim ---------------------------------------
def _half(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])


def _zip_without_model_description(path: Path) -> None:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("resources/readme.txt", "nothing here")


ARCHIVE_CASES = [  # (id, target, spoil, message)
    ("ssp: text", "ssp", lambda p: p.write_text("not a zip"),
     r"system\.ssp: not a readable SSP archive \(a zip file\): File is not a zip file"),
    ("ssp: truncated", "ssp", _half, r"system\.ssp: not a readable SSP archive"),
    ("ssp: empty", "ssp", lambda p: p.write_bytes(b""), r"system\.ssp: not a readable SSP"),
    ("ssp: zip without the ssd", "ssp", _zip_without_model_description,
     r"system\.ssp: no variant SystemStructure\.ssd; it has \[\]"),
    ("fmu: text", "fmu", lambda p: p.write_text("not a zip"),
     r"component Gain: .*Gain\.fmu: not a readable FMU \(BadZipFile: File is not a zip file\)"),
    ("fmu: truncated", "fmu", _half, r"component Gain: .*Gain\.fmu: not a readable FMU"),
    ("fmu: empty", "fmu", lambda p: p.write_bytes(b""), r"Gain\.fmu: not a readable FMU"),
    ("fmu: no modelDescription.xml", "fmu", _zip_without_model_description,
     r"Gain\.fmu: not a readable FMU \(KeyError"),
    ("fmu: a folder", "fmu", lambda p: (p.unlink(), p.mkdir()),
     r"component Gain: FMU '.*Gain\.fmu' not found"),
    ("fmu: missing", "fmu", lambda p: p.unlink(), r"component Gain: FMU '.*Gain\.fmu' not found"),
]


@pytest.mark.parametrize("name, target, spoil, message", ARCHIVE_CASES,
                         ids=[c[0] for c in ARCHIVE_CASES])
def test_a_damaged_archive_is_one_clear_line(mocks, tmp_path, capsys, name, target, spoil,
                                              message):
    folder = tmp_path / "system"
    shutil.copy(mocks["Gain"], tmp_path / "Gain.fmu")
    ssd = write_ssd(folder, {"Ramp": mocks["Ramp"], "Gain": tmp_path / "Gain.fmu"},
                    ["Ramp.y -> Gain.u"])
    system = ssd
    if target == "ssp":
        system = tmp_path / "system.ssp"
        with zipfile.ZipFile(system, "w") as z:
            z.write(ssd, "SystemStructure.ssd")
        spoil(system)
    else:
        spoil(tmp_path / "Gain.fmu")
    assert cli(["run", str(system), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 2  # the heading and the one problem
    assert files_left(tmp_path / "out") == []


# -- 4. arguments -----------------------------------------------------------------------------
ARGUMENT_CASES = [  # (id, extra arguments, message)
    ("stop not a number", ["--stop", "abc"], "argument --stop: invalid float value: 'abc'"),
    ("stop nan", ["--stop", "nan"], "error: stop = nan: must be a finite number of seconds"),
    ("stop inf", ["--stop", "inf"], "error: stop = inf: must be a finite number of seconds"),
    ("stop before start", ["--stop", "-1"], "error: stop = -1.0: must be > start = 0.0 s"),
    ("step zero", ["--step", "0"], "error: step = 0.0: must be > 0 s"),
    ("step negative", ["--step", "-0.01"], "error: step = -0.01: must be > 0 s"),
    ("step subnormal", ["--step", "1e-320"],
     "error: stop - start = 0.05 s in steps of 1e-320 s is inf steps; more than 1e+09 are "
     "refused"),
    ("absurd step count", ["--stop", "1e12", "--step", "1e-3"],
     "is 1e+15 steps; more than 1e+09 are refused"),
    ("step below time resolution", ["--start", "1e10", "--stop", "10000000000.5", "--step",
                                    "1e-9"], "step = 1e-09 s is below the resolution of a "
                                             "double at t = 10000000000.5 s"),
    ("not whole steps", ["--stop", "0.055"], "is not a whole number of steps of 0.01 s"),
    ("unknown algorithm", ["--algorithm", "runge-kutta"],
     "argument --algorithm: invalid choice: 'runge-kutta'"),
    ("jacobi with a fraction of a ns", ["--algorithm", "jacobi", "--step", "2.5e-10",
                                        "--stop", "1e-9"],
     "step = 2.5e-10 s is not a whole number of nanoseconds"),
    ("record an unknown variable", ["--record", "Gain.nope"],
     "record: 'Gain.nope' is not a Component.variable of this system"),
    ("record an input", ["--record", "Gain.u"], "record: 'Gain.u' is not an output"),
    ("record a string", ["--record", "Counter.label"],
     "record: 'Counter.label' is a String output; only numbers are recorded"),
    ("record twice", ["--record", "Gain.y", "Gain.y"], "record: a variable is listed twice"),
    ("variant as a path", ["--variant", "../SystemStructure"],
     "variant '../SystemStructure': must be the plain name of an .ssd file"),
    ("variant hidden", ["--variant", ".hidden"], "variant '.hidden': must be the plain name"),
    ("variant on an ssd", ["--variant", "smc-nominal"],
     "variant 'smc-nominal' cannot apply to"),
]


@pytest.mark.parametrize("name, extra, message", ARGUMENT_CASES,
                         ids=[c[0] for c in ARGUMENT_CASES])
def test_a_bad_argument_is_refused_up_front(mocks, tmp_path, capsys, name, extra, message):
    ssd = base_system(tmp_path / "system", mocks)
    out = tmp_path / "out"
    tic = time.perf_counter()
    try:
        status = cli(["run", str(ssd), "--out", str(out)] + extra)
    except SystemExit as exc:  # argparse's own refusals
        status = exc.code
    assert time.perf_counter() - tic < 60  # refused, not attempted (a hang would be minutes)
    err = capsys.readouterr().err
    assert status == 2 and message in err and "Traceback" not in err, err
    assert files_left(out) == []


def test_the_variant_of_an_ssd_file_is_its_own_name(ssp, tmp_path, capsys):
    folder = tmp_path / "ssp"
    with zipfile.ZipFile(ssp) as z:
        z.extractall(folder)
    out = tmp_path / "out"
    # an .ssd with another --variant: refused, nothing filed under the variant's name
    assert cli(["run", str(folder / "SystemStructure.ssd"), "--variant", "smc-nominal",
                "--stop", "0.01", "--out", str(out)]) == 2
    assert "variant 'smc-nominal' cannot apply to" in capsys.readouterr().err
    assert files_left(out) == []
    # the variant's own .ssd (with or without --variant) is filed under its name
    for extra in ([], ["--variant", "smc-nominal"]):
        assert cli(["run", str(folder / "smc-nominal.ssd"), "--stop", "0.01", "--out",
                    str(out)] + extra) == 0
        assert files_left(out) == ["smc-nominal.csv", "smc-nominal.json"]
    assert json.loads((out / "smc-nominal.json").read_text())["complete"] is True


# -- 5. the output folder -----------------------------------------------------------------------
def test_out_on_a_file_or_under_a_file_is_refused(mocks, tmp_path, capsys):
    ssd = base_system(tmp_path / "system", mocks)
    a_file = tmp_path / "results.txt"
    a_file.write_text("keep me")
    for out, message in ((a_file, f"error: --out {a_file}: is a file, not a folder"),
                         (a_file / "sub", f"error: --out {a_file / 'sub'}: cannot create the "
                                          "folder: Not a directory")):
        assert cli(["run", str(ssd), "--out", str(out)]) == 2
        assert capsys.readouterr().err.strip() == message
    assert a_file.read_text() == "keep me"


def _private_mount(tmp_path: Path, options: str, script: str, *args) -> dict:
    """Run ``script`` (Python) in a child with a tmpfs mounted (``options``) at its first
    argument, in a private mount namespace (nothing leaks); skip if that is not possible."""
    if shutil.which("unshare") is None:
        pytest.skip("needs unshare (util-linux) for a private tmpfs")
    mount = tmp_path / "mnt"
    mount.mkdir()
    proc = subprocess.run(
        ["unshare", "-m", "--propagation", "private", "sh", "-c",
         'mount -t tmpfs -o "$1" none "$2" || exit 97; shift 2; exec "$@"', "sh", options,
         str(mount), sys.executable, "-c", script, str(mount), *args],
        capture_output=True, text=True, timeout=600, cwd=ROOT)
    if proc.returncode == 97 or "unshare failed" in proc.stderr:
        pytest.skip(f"cannot mount a private tmpfs here: {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


# Runs the CLI into the mounted folder sys.argv[1] and reports what it left there.
CLI_IN_MOUNT = r"""
import json, os, subprocess, sys, tempfile
out, argv = sys.argv[1], json.loads(sys.argv[2])
tmp = tempfile.mkdtemp()
p = subprocess.run([sys.executable, "-m", "cosim", "run", *argv, "--out", out],
                   capture_output=True, text=True, env=dict(os.environ, TMPDIR=tmp))
report = {"rc": p.returncode, "stderr": p.stderr, "files": sorted(os.listdir(out)),
          "tmp": os.listdir(tmp)}
for name in report["files"]:
    path = os.path.join(out, name)
    if name.endswith(".json"):
        report["sidecar"] = json.load(open(path))
    if name.endswith((".csv", ".partial")):
        text = open(path).read()
        report["ends_with_newline"] = text.endswith("\n")
        report["csv_rows"] = text.count("\n") - 1
        report["widths"] = sorted({len(l.split(",")) for l in text.splitlines()})
print(json.dumps(report))
"""


def test_out_on_a_read_only_folder_is_refused(mocks, tmp_path):
    ssd = base_system(tmp_path / "system", mocks)
    if os.geteuid() != 0:  # permissions stop an ordinary user
        out = tmp_path / "ro"
        out.mkdir(mode=0o555)
        proc = subprocess.run([sys.executable, "-m", "cosim", "run", str(ssd), "--out",
                               str(out)], capture_output=True, text=True, cwd=ROOT)
        r = {"rc": proc.returncode, "stderr": proc.stderr, "files": files_left(out)}
    else:  # root ignores permissions: a read-only file system stops everybody
        r = _private_mount(tmp_path, "ro,size=64k", CLI_IN_MOUNT, json.dumps([str(ssd)]))
    assert r["rc"] == 2 and r["files"] == []
    assert re.fullmatch(r"error: cannot write .*SystemStructure\.csv\.partial: (Read-only file "
                        r"system|Permission denied)\n", r["stderr"]), r["stderr"]


def test_disk_full_keeps_whole_rows_frees_the_fmus_and_says_so(mocks, tmp_path):
    # 1e5 rows of five numbers need ~9 MB; the tmpfs has 256 KiB
    ssd = base_system(tmp_path / "system", mocks, stop=100.0, step=1e-3)
    r = _private_mount(tmp_path, "size=256k", CLI_IN_MOUNT,
                       json.dumps([str(ssd), "--record", "Ramp.y", "Gain.y", "Int.x",
                                   "Sink.n_seen"]))
    assert r["rc"] == 1, r
    assert re.fullmatch(r"simulation failed: record at t = [0-9.]+ s: writing the results "
                        r"failed: \[Errno 28\] No space left on device\n", r["stderr"]), r
    assert r["files"] == ["SystemStructure.csv", "SystemStructure.json"]
    side = r["sidecar"]
    assert side["complete"] is False and side["reason"] == "recorder"
    assert "No space left on device" in side["message"]
    assert side["rows"] == r["csv_rows"] > 1000 and r["ends_with_newline"]
    assert r["widths"] == [5]  # whole rows only: no half row at the end
    assert r["tmp"] == []  # FMUs freed and their extraction folders removed


# A run whose k-th os.write writes half its bytes and every later one fails with ENOSPC, as
# a device that fills up (no tmpfs needed).
FULL_DISK = r"""
import errno, json, os, sys, tempfile
import cosim, cosim.recorder as rec
calls, fail_at, real_write = [0], int(sys.argv[3]), os.write
def write(fd, data):
    if fd != csv._fd:  # os.write is the process's: count the CSV's writes only
        return real_write(fd, data)
    calls[0] += 1
    if calls[0] > fail_at:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    return real_write(fd, bytes(data[:len(data) // 2]) if calls[0] == fail_at else data)
rec.os.write = write
sim = cosim.CoSimulation(cosim.read_system_description(sys.argv[1]))
csv = cosim.CsvRecorder(os.path.join(sys.argv[2], "run.csv"), block_rows=100)
try:
    sim.run(recorder=csv)
    outcome = "completed"
except cosim.RecordingError as exc:
    outcome = str(exc)
print(json.dumps({"outcome": outcome, "freed": [f.slave is None for f in sim.fmus.values()],
                  "tmp": os.listdir(tempfile.gettempdir())}))
"""


@pytest.mark.parametrize("fail_at, rows, when", [
    (1, None, None),   # the header: refused before any FMU is loaded
    (3, 100, 1.99),    # the second block of 100 rows, mid-run
    (7, 500, 5.0),     # the last row, written when the recorder closes
])
def test_a_recorder_failing_with_enospc_mid_run(mocks, tmp_path, fail_at, rows, when):
    ssd = base_system(tmp_path / "system", mocks, stop=5.0, step=1e-2)  # 501 rows
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    out.mkdir(), tmp.mkdir()
    proc = subprocess.run([sys.executable, "-c", FULL_DISK, str(ssd), str(out), str(fail_at)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300,
                          env=dict(os.environ, TMPDIR=str(tmp)))
    if rows is None:
        assert "cosim.recorder.OutputError: cannot write" in proc.stderr
        assert "No space left on device" in proc.stderr
        assert files_left(out) == [] and files_left(tmp) == []
        return
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout.splitlines()[-1])
    assert r["outcome"] == (f"record at t = {when:g} s: writing the results failed: [Errno 28] "
                            "No space left on device"), r
    assert all(r["freed"]) and r["tmp"] == [] and files_left(tmp) == []
    side = json.loads((out / "run.json").read_text())
    data = read_csv(out / "run.csv")
    assert side["complete"] is False and side["reason"] == "recorder"
    assert side["rows"] == len(data["time"]) == rows  # whole blocks, no half row
    assert side["last_time"] == data["time"][-1] == pytest.approx((rows - 1) * 1e-2)
    assert (out / "run.csv").read_bytes().endswith(b"\n")
    assert files_left(out) == ["run.csv", "run.json"]


# -- 6. two runs, one output ------------------------------------------------------------------
def _default_sigint():
    """Give a child the default SIGINT: started from a background job (``make mutation &``, a
    CI step), the test process ignores SIGINT and its children would inherit that, and the
    master rightly leaves an ignored SIGINT alone (cosim.execution._Signals). On Linux the
    child also dies with the test process (PR_SET_PDEATHSIG): a test killed by a timeout, as
    mutmut kills one, leaves no long run behind."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        import ctypes
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # 1 = PR_SET_PDEATHSIG


def _stop(proc: subprocess.Popen, timeout: float = 120):
    """SIGINT ``proc`` and wait for it; kill it if it does not end within ``timeout`` s."""
    proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise


def test_two_runs_into_one_file_are_exclusive(mocks, tmp_path):
    # long enough never to end by itself before the SIGINT, however slow a loaded machine
    # (or mutmut's trampolines) makes it: 1000 s took 102 s there and finished first
    long = base_system(tmp_path / "long", mocks, stop=50000.0, step=1e-3)
    short = base_system(tmp_path / "short", mocks)
    out = tmp_path / "out"
    first = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(long), "--out", str(out)],
                             cwd=ROOT, stderr=subprocess.PIPE, text=True,
                             preexec_fn=_default_sigint)
    try:
        partial = out / "SystemStructure.csv.partial"
        for _ in range(1200):
            if partial.exists() and partial.stat().st_size > 0:
                break
            time.sleep(0.05)
        second = subprocess.run([sys.executable, "-m", "cosim", "run", str(short), "--out",
                                 str(out)], cwd=ROOT, capture_output=True, text=True)
        assert second.returncode == 2
        assert second.stderr == (f"error: {out / 'SystemStructure.csv'}: another run is writing "
                                 "it (its SystemStructure.csv.partial is locked); wait for "
                                 "that run or choose another output folder or name\n")
        assert files_left(out) == ["SystemStructure.csv.partial"]
    finally:
        _stop(first)
    assert first.returncode == 130
    side = json.loads((out / "SystemStructure.json").read_text())
    assert side["rows"] == len(read_csv(out / "SystemStructure.csv")["time"]) > 1
    assert side["interrupted"] is True and side["stop"] == 50000.0  # the first run's own
    # afterwards, a run into the same name replaces both files (never one of each)
    assert cli(["run", str(short), "--out", str(out)]) == 0
    side = json.loads((out / "SystemStructure.json").read_text())
    assert side["complete"] and side["rows"] == len(read_csv(out / "SystemStructure.csv")["time"])
    assert side["stop"] == 0.05 and files_left(out) == ["SystemStructure.csv",
                                                        "SystemStructure.json"]


def test_a_partial_file_left_by_a_killed_run_does_not_block_the_next(mocks, tmp_path):
    ssd = base_system(tmp_path / "system", mocks)
    out = tmp_path / "out"
    out.mkdir()
    (out / "SystemStructure.csv.partial").write_text("time [s]\n0,half a r")
    assert cli(["run", str(ssd), "--out", str(out)]) == 0
    assert files_left(out) == ["SystemStructure.csv", "SystemStructure.json"]


# -- 7. signals -------------------------------------------------------------------------------
@pytest.mark.parametrize("signals, status, message", [
    ([signal.SIGINT], 130, "interrupted by the user at t = "),
    ([signal.SIGTERM], 143, "stopped by SIGTERM at t = "),
    ([signal.SIGINT, signal.SIGINT], 130, "interrupted by the user at t = "),
])
def test_an_interrupted_run_keeps_its_rows_and_says_so(ssp, tmp_path, signals, status, message):
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(ssp), "--stop", "30",
                             "--out", str(out)], cwd=ROOT, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, TMPDIR=str(tmp)), preexec_fn=_default_sigint)
    partial = out / "SystemStructure.csv.partial"
    for _ in range(2400):
        if partial.exists() and partial.stat().st_size > 50_000:
            break
        time.sleep(0.05)
    for s in signals:
        proc.send_signal(s)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == status, err
    assert err.startswith(message) and "fmi2Fatal" not in err and "Traceback" not in err, err
    assert err.rstrip().endswith("the rows so far are kept, the sidecar says interrupted")
    side = json.loads((out / "SystemStructure.json").read_text())
    data = read_csv(out / "SystemStructure.csv")
    assert side["complete"] is False and side["interrupted"] is True
    assert side["reason"] == "interrupted" and side["signal"] == signal.Signals(signals[0]).name
    assert side["rows"] == len(data["time"]) > 1000
    assert data["time"][-1] == pytest.approx(side["last_time"], abs=1e-12)
    assert np.isfinite(data["Plant.q.th1"]).all()
    assert files_left(out) == ["SystemStructure.csv", "SystemStructure.json"]
    assert files_left(tmp) == []  # FMUs freed, .ssp and .fmu extraction folders removed


# -- 8. a NaN is blamed on the FMU whose output went bad -------------------------------------
def test_a_controller_nan_is_blamed_on_the_controller(ssp, tmp_path, capsys):
    folder = tmp_path / "ssp"
    with zipfile.ZipFile(ssp) as z:
        z.extractall(folder)
    ssv = folder / "parameters" / "fsmc-nominal" / "Controller.ssv"
    edit(ssv, "</ssv:Parameters>", '<ssv:Parameter name="Ks.th1"><ssv:Real value="1e308"/>'
                                   "</ssv:Parameter></ssv:Parameters>")
    out = tmp_path / "out"
    assert cli(["run", str(folder), "--stop", "0.1", "--out", str(out)]) == 1
    lines = capsys.readouterr().err.splitlines()
    # the Controller's own error, printed when it came (cosim.fmulog), then the master's report
    assert lines[0].startswith("Controller: FMU error at t = 0 s: outputs at t = 0.0 are "
                               "invalid: u."), lines[0]
    first = next(line for line in lines if line.startswith("simulation failed"))
    assert re.fullmatch(r"simulation failed: Controller: output u\.\w+ = (nan|inf|-inf) at "
                        r"t = 0 s is not finite \(fmi2GetReal\); FMU log:", first), first
    side = json.loads((out / "SystemStructure.json").read_text())
    assert side["failed_component"] == "Controller" and side["reason"] == "non-finite output"
