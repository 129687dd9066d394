"""The reaching laws beyond the paper (spacerobot.control, module docstring): BLSMC, NFSMC,
STSMC and the free-floating mode FREE, by hand-computed values, by physics, and as FMUs (the
master on the SSP equals the monolithic loop with the same mode)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cosim
from cosim import CoSimulation
from cosim.ssd import read_system_description, with_parameters
from spacerobot import config as cfg
from spacerobot import robot, variants
from spacerobot.control import (MODES, ReachingLaw, advance_twisting, nonlinear_map,
                                switching_term)
from spacerobot.dynamics import RobotDynamics
from spacerobot.fuzzy import FuzzyMap
from spacerobot.parameters import ParameterError
from spacerobot.simulation import simulate

PAPER_MAP = FuzzyMap()


def test_boundary_layer_is_sat_of_s_over_phi():
    s = np.array([-1.0, -0.25, 0.0, 0.1, 2.0])
    got = switching_term(s, "BLSMC", PAPER_MAP, ReachingLaw(boundary_layer=0.5))
    np.testing.assert_array_equal(got, [-1.0, -0.5, 0.0, 0.2, 1.0])


def test_nonlinear_fuzzy_map_by_hand():
    """Input centres 0, +-5/3, +-10/3, +-5 (the paper's sets, a partition): the output is the
    linear interpolation of the singletons (-5, -4.5, -3.5, 0, 3.5, 4.5, 5) between them."""
    f = nonlinear_map(PAPER_MAP, ReachingLaw())
    s = np.array([0.0, 5 / 3, 2.5, -5 / 3, 10.0, 0.1])
    np.testing.assert_allclose(f(s), [0.0, 3.5, 4.0, -3.5, 5.0, 0.1 * 3.5 / (5 / 3)], rtol=1e-14)
    assert f(np.array([0.1]))[0] > 0.1  # steeper than the identity near 0 (the paper's words)
    # the general Sugeno formula gives the same numbers (the partition shortcut is exact)
    np.testing.assert_allclose(f.weighted_average(s), f(s), rtol=1e-14, atol=1e-15)


def test_super_twisting_term_and_state_by_hand():
    law = ReachingLaw(st_lambda=1.5, st_alpha=1.1)
    s = np.array([4.0, -0.25, 0.0])
    v = np.array([0.5, 0.5, -0.2])
    np.testing.assert_allclose(switching_term(s, "STSMC", PAPER_MAP, law, v),
                               [1.5 * 2.0 + 0.5, -1.5 * 0.5 + 0.5, -0.2], rtol=1e-15)
    np.testing.assert_allclose(advance_twisting(v, s, 1e-3, "STSMC", law),
                               [0.5011, 0.4989, -0.2], rtol=1e-15)
    assert advance_twisting(v, s, 1e-3, "FSMC", law) is v  # other modes keep no state


def test_free_floating_leaves_the_base_unactuated_and_the_joints_on_command():
    """FREE: the base entries of Q are exactly 0 and, with the plant equal to the model, the
    joints get exactly the commanded accelerations (to rounding: measured 1e-13, asserted
    1e-9 relative)."""
    ctrl = cfg.ControllerConfig(mode="FREE").law()
    dyn = RobotDynamics(robot.nominal())
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, qd = rng.uniform(-0.8, 0.8, 9), rng.uniform(-0.5, 0.5, 9)
        qdd_cmd = rng.normal(size=9)
        force = ctrl.free_floating_force(q, qd, qdd_cmd)
        assert np.all(force[:6] == 0.0)
        qdd = dyn.forward_dynamics(q, qd, force)
        np.testing.assert_allclose(qdd[6:], qdd_cmd[6:], rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_free_floating_conserves_momentum_while_the_arm_moves():
    """Free-floating, no disturbance, 20 s: the base is unactuated, so the system's linear and
    angular momentum stay what the initial rates give them (<= 1e-9 relative: RK4 at 1 ms
    conserves them to ~1e-13, docs/validation.md), while the joints track the manoeuvre."""
    loop = variants.closed_loop("fsmc-nominal")
    plant = dataclasses.replace(loop.plant, qd0=np.array([0.01, -0.02, 0.015, 0.01, 0.0, -0.01,
                                                           0.0, 0.0, 0.0]))
    loop = dataclasses.replace(loop, plant=plant,
                               controller=dataclasses.replace(loop.controller, mode="FREE"))
    run = simulate(loop, stop=20.0)
    dyn = RobotDynamics(plant.robot)
    momenta = np.array([np.concatenate(dyn.momentum(q, qd)) for q, qd in zip(run["q"], run["qd"])])
    scale = np.max(np.abs(momenta))
    assert scale > 0.1
    assert np.max(np.abs(momenta - momenta[0])) <= 1e-9 * scale
    assert np.all(run["u"][:, :6] == 0.0)
    joint_error = np.abs(run["q_des"][-1, 6:] - run["q"][-1, 6:])
    assert np.all(joint_error < 1e-3), joint_error
    assert np.max(np.abs(run["q"][:, 3:6] - run["q"][0, 3:6])) > 1e-3  # the base reacts


@pytest.mark.parametrize("bad, message", [
    ({"boundary_layer": 0.0}, r"boundary_layer = 0.0: must be a finite number > 0"),
    ({"supertwisting.alpha": -1.0}, r"supertwisting.alpha = -1.0: must be a finite number > 0"),
    ({"nonlinear_fuzzy.PS": 6.0}, r"nonlinear_fuzzy.\* = .*must not decrease"),
    ({"mode": "PID"}, r"mode = 'PID': must be one of FSMC, SMC, BLSMC, NFSMC, STSMC, FREE"),
])
def test_bad_reaching_parameters_are_refused(bad, message):
    values = {**cfg.ControllerConfig().to_parameters(), **bad}
    with pytest.raises(ParameterError, match=message):
        cfg.ControllerConfig.from_parameters(values)


@pytest.mark.fmu
@pytest.mark.parametrize("mode", [m for m in MODES if m not in ("FSMC", "SMC")])
def test_master_equals_the_monolithic_loop_in_every_mode(ssp, mode):
    """1 s of the nominal variant with the mode set through the SSP: the master's states and
    actuation equal the monolithic loop's bit for bit (same operations in the same order)."""
    system = with_parameters(read_system_description(ssp, "fsmc-nominal"),
                             {"Controller.mode": mode})
    result = CoSimulation(system).run(stop=1.0, recorder=cosim.MemoryRecorder()).result()
    loop = variants.closed_loop("fsmc-nominal")
    loop = dataclasses.replace(loop, controller=dataclasses.replace(loop.controller, mode=mode))
    ref = simulate(loop, stop=1.0)
    desc = robot.nominal()
    for k, c in enumerate(desc.coordinates()):
        np.testing.assert_array_equal(result[f"Plant.q.{c.name}"], ref["q"][:, k])
    for k, c in enumerate(desc.channels()):
        np.testing.assert_array_equal(result[f"Controller.u.{c.name}"], ref["u"][:, k])
