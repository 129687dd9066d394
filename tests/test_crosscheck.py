"""The committed FMI cross-check files (fmus/<block>/crosscheck/) against fresh FMUs.

Each FMU is run with fmpy.simulate_fmu on its committed input and options, exactly as a user
of the cross-check would, and compared with the committed reference within crosscheck.TOL
(relative to each signal's largest magnitude; 1e-9: the files hold round-trip floats, so on
the machine that wrote them the result is the same bits, and 1e-9 leaves room for a different
libm / BLAS / pinocchio build). If a change of the model is intended, regenerate the files with
``python -m verification.crosscheck --write`` and commit them.
"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy.util import read_csv, validate_result

from verification import crosscheck
from fmu_helpers import Fmu

pytestmark = pytest.mark.fmu
MODELS = list(crosscheck.EXPERIMENTS)


@pytest.mark.parametrize("model", MODELS)
def test_committed_files_are_complete_and_what_the_script_writes(model):
    exp = crosscheck.EXPERIMENTS[model]
    opt = crosscheck.read_opt(exp.path("ref.opt"))
    assert opt == {"StartTime": exp.start, "StopTime": exp.stop, "StepSize": exp.step,
                   "RelTol": exp.rel_tol}
    assert exp.path("ref.opt").read_text() == crosscheck.opt_text(exp)
    ref = read_csv(str(exp.path("ref.csv")))
    assert ref.dtype.names == ("time", *exp.outputs) and len(exp.outputs) <= 11
    np.testing.assert_allclose(ref["time"], exp.grid(), rtol=0, atol=1e-12)
    if exp.inputs is None:
        assert not exp.path("in.csv").exists()
    else:
        assert exp.path("in.csv").read_text() == crosscheck.input_text(exp)


@pytest.mark.parametrize("model", MODELS)
def test_fmu_reproduces_its_committed_reference(fmu_dir, model):
    exp = crosscheck.EXPERIMENTS[model]
    opt = crosscheck.read_opt(exp.path("ref.opt"))
    ref = read_csv(str(exp.path("ref.csv")))
    inp = exp.path("in.csv") if exp.inputs is not None else None
    result = crosscheck.simulate(exp, fmu_dir / f"{model}.fmu", inp, opt)
    diff = crosscheck.max_relative_difference(result, ref)
    assert max(diff.values()) <= crosscheck.TOL, diff
    assert validate_result(result, ref) == 0  # the cross-check's own tube test


def test_controller_reference_holds_for_an_importer_that_sets_inputs_before_reading(fmu_dir,
                                                                                     tmp_path):
    # fmpy records a feedthrough FMU's outputs after fmi2DoStep, before the next inputs are set
    # (verification/crosscheck.py). An importer that sets the inputs of t_n+1 first reads outputs one
    # input step newer. The reference must still pass the cross-check's tube test for it.
    exp = crosscheck.EXPERIMENTS["Controller"]
    fmu = Fmu(fmu_dir, "Controller", tmp_path)
    vr = fmu.vr
    inp = read_csv(str(exp.path("in.csv")))
    names = [n for n in inp.dtype.names if n != "time"]
    slave = fmu.instance("c")
    slave.setupExperiment(startTime=exp.start, stopTime=exp.stop)
    slave.enterInitializationMode()
    slave.setReal([vr[n] for n in names], [float(inp[n][0]) for n in names])
    slave.exitInitializationMode()
    outputs = [vr[n] for n in exp.outputs]
    rows = [slave.getReal(outputs)]
    for k in range(1, len(inp)):
        slave.doStep(currentCommunicationPoint=float(inp["time"][k - 1]),
                     communicationStepSize=float(inp["time"][k] - inp["time"][k - 1]))
        slave.setReal([vr[n] for n in names], [float(inp[n][k]) for n in names])
        rows.append(slave.getReal(outputs))
    Fmu.close(slave)
    other = np.array([(t, *r) for t, r in zip(inp["time"], rows)],
                     dtype=[("time", float)] + [(n, float) for n in exp.outputs])
    ref = read_csv(str(exp.path("ref.csv")))
    assert validate_result(other, ref) == 0
    # ... while differing from it by one input step of change: observed at most 1.07e-2 of the
    # signal's magnitude (u.torque_x); the bound 5e-2 says "one step, not a wrong model".
    diff = crosscheck.max_relative_difference(other, ref)
    assert 1e-6 < max(diff.values()) < 0.05, diff
