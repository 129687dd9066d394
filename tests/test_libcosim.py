"""The packed SSP in a second FMI tool, libcosim (libcosimpy), against our master.

libcosim's fixed-step algorithm is a Jacobi scheme (all FMUs step, then outputs are transferred;
src/cosim/algorithm/fixed_step_algorithm.cpp): from the second step on, the plant integrates the
control of the previous communication point. Our master's default is Gauss-Seidel by
feedthrough; its ``algorithm="jacobi"`` is libcosim's schedule. So: libcosim must equal our
Jacobi exactly (every output and the time grid, bit for bit), and differ from our Gauss-Seidel
by a first-order amount that halves with the step.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("libcosimpy")

import cosim  # noqa: E402
from spacerobot import variants  # noqa: E402
from verification.libcosim_run import GROUPS, compare, run_libcosim  # noqa: E402
from spacerobot import config as cfg  # noqa: E402

pytestmark = pytest.mark.fmu
CASE = "fsmc-disturbance"  # all four FMUs active, String and Boolean parameters from the .ssv
STOP = 1.0


def test_libcosim_runs_the_ssp_unchanged_and_differs_from_our_master_at_first_order(ssp):
    lc = run_libcosim(ssp, CASE, STOP, 1e-3)
    ours = cosim.simulate(ssp, variant=CASE, stop=STOP, step=1e-3)
    assert set(lc) == set(ours)  # every output of every FMU, same keys
    np.testing.assert_allclose(lc["time"], ours["time"], rtol=0, atol=1e-15)

    # The parameter sets were applied (libcosim only warns when one fails): the plant starts
    # at the case's q0 and the disturbance is on (the Controller's mode: see the bounds below,
    # SMC's u would differ by tens of N).
    q0 = cfg.Q_START + variants.INITIAL_DEVIATION
    np.testing.assert_array_equal([lc[f"Plant.q.{c}"][0] for c in cfg.COORDINATES], q0)
    # Sources without inputs agree to rounding (libcosim's time is t = n h_ns / 1e9 s).
    for comp in ("Trajectory", "Disturbance"):
        for key in (k for k in lc if k.startswith(comp + ".")):
            np.testing.assert_allclose(lc[key], ours[key], rtol=0, atol=1e-15, err_msg=key)
    assert np.abs(lc["Disturbance.d.torque_x"]).max() > 0.1

    # The difference is exactly libcosim's schedule: our Jacobi algorithm gives the same bits,
    # time grid included (libcosim's integer nanoseconds).
    jacobi = cosim.simulate(ssp, variant=CASE, stop=STOP, step=1e-3, algorithm="jacobi")
    assert set(jacobi) == set(lc)
    for key in lc:
        np.testing.assert_array_equal(lc[key], jacobi[key], err_msg=key)

    # ... and it is first order in h: halving the step halves it (observed ratio 2.00 in every
    # group; [1.8, 2.2] allows for the second-order remainder), and at h = 1 ms its size is that
    # of one step of control delay: observed q 1.1e-4, qd 2.9e-4, u 0.38, s 7.0e-4 (bounds 2x).
    d1 = compare(lc, ours)
    d2 = compare(run_libcosim(ssp, CASE, STOP, 5e-4),
                 cosim.simulate(ssp, variant=CASE, stop=STOP, step=5e-4))
    bounds = {"q": 2.5e-4, "qd": 6e-4, "u": 0.8, "s": 1.5e-3}
    for group in GROUPS:
        assert 0 < d1[group] <= bounds[group], (group, d1[group])
        assert 1.8 <= d1[group] / d2[group] <= 2.2, (group, d1[group], d2[group])


NATIVE = Path(__file__).resolve().parent.parent / "build" / "native" / "SpaceRobot.ssp"


@pytest.mark.skipif(not NATIVE.is_file(), reason="no native FMUs (make native)")
def test_libcosim_runs_the_native_ssp_as_our_jacobi_does():
    """The native SSP in libcosim: every output and the time grid equal to our master's Jacobi
    (which runs its compiled loop here) bit for bit."""
    lc = run_libcosim(NATIVE, CASE, STOP, 1e-3)
    sim = cosim.CoSimulation(cosim.read_system_description(NATIVE, CASE), algorithm="jacobi")
    r = sim.run(stop=STOP, step=1e-3, recorder=cosim.MemoryRecorder())
    jacobi = r.result()
    assert set(jacobi) == set(lc) and r.status["complete"]
    for key in lc:
        np.testing.assert_array_equal(lc[key], jacobi[key], err_msg=key)


@pytest.mark.skipif(not NATIVE.is_file(), reason="no native FMUs (make native)")
@pytest.mark.fmu
def test_libcosim_runs_the_native_dual_arm_ssp_as_our_jacobi_does(tmp_path):
    """The dual-arm robot (spacerobot/data/dual_paper.toml) as native FMUs, built with the one
    command, in libcosim: every output (both arms' end effectors included) and the time grid
    equal to our master's Jacobi bit for bit."""
    from native import build as native_build
    robot_file = Path(__file__).resolve().parent.parent / "spacerobot" / "data" / "dual_paper.toml"
    out = tmp_path / "dual"
    assert native_build.main(["--robot", str(robot_file), "--out", str(out)]) == 0
    ssp = out / "SpaceRobot.ssp"
    lc = run_libcosim(ssp, "fsmc", 1.0, 1e-3)
    sim = cosim.CoSimulation(cosim.read_system_description(ssp, "fsmc"), algorithm="jacobi")
    r = sim.run(stop=1.0, step=1e-3, recorder=cosim.MemoryRecorder())
    jacobi = r.result()
    assert set(jacobi) == set(lc) and r.status["complete"]
    assert "Plant.ee_velocity.right.z" in lc
    for key in lc:
        np.testing.assert_array_equal(lc[key], jacobi[key], err_msg=key)
