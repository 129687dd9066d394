"""FMI life cycle of the FMUs in one process: reset, several instances, freeing.

Through fmpy's FMU2Slave, so every call goes through the FMU's shared library as it would in
any importing tool (pythonfmu's fmi2Reset re-creates the Python slave object; fmi2FreeInstance
drops the wrapper's reference to it).
"""
from __future__ import annotations

import gc
import resource
import sys

import numpy as np
import pytest

import fmu_helpers
from spacerobot.config import COORDINATES

pytestmark = pytest.mark.fmu
PLANT_INPUTS = {"u.tau1": 0.3, "u.torque_y": -0.2, "u.force_z": 1.0, "d.tau2": 0.05}
CONTROLLER_INPUTS = {"q_des.th2": 0.2, "q.x": 0.01, "qd.phi": 0.1, "qdd_des.th1": 0.02}


class Fmu(fmu_helpers.Fmu):
    """The shared helper, with inputs that change from step to step."""

    def step(self, slave, k, inputs=None) -> np.ndarray:
        """Set the inputs scaled by (1 + 0.01 k), step from k H over H, return the outputs."""
        scaled = {key: value * (1 + 0.01 * k) for key, value in (inputs or {}).items()}
        return super().step(slave, k, scaled)

    def run(self, slave, n, inputs=None, parameters=None) -> np.ndarray:
        self.initialize(slave, parameters)
        first = np.array(slave.getReal(self.outputs))
        return np.vstack([first] + [self.step(slave, k, inputs) for k in range(n)])


def live(cls_prefix: str, cls_name: str) -> int:
    """Live objects of the FMU's slave class (module ``<prefix>_fmu_<tag>``), after a gc pass."""
    gc.collect()
    classes = [getattr(m, cls_name) for n, m in list(sys.modules.items())
               if n.startswith(f"{cls_prefix}_fmu_") and hasattr(m, cls_name)]
    assert classes, f"no module {cls_prefix}_fmu_* loaded"
    return sum(isinstance(o, tuple(classes)) for o in gc.get_objects())


@pytest.mark.parametrize("name, inputs, parameters", [
    ("Plant", PLANT_INPUTS, {"q0.th1": 0.4, "qd0.x": 0.01}),
    ("Controller", CONTROLLER_INPUTS, {"Kp.th2": 4.0}),
    ("Trajectory", None, {"tf": 5.0}),
    ("Disturbance", None, {"gain": 2.0}),
])
def test_reset_and_run_again_gives_the_same_bits(fmu_dir, tmp_path, name, inputs, parameters):
    fmu = Fmu(fmu_dir, name, tmp_path)
    slave = fmu.instance()
    first = fmu.run(slave, 30, inputs, parameters)
    slave.terminate()
    slave.reset()
    second = fmu.run(slave, 30, inputs, parameters)
    np.testing.assert_array_equal(first, second)
    # fmi2Reset restores the start values: without the parameters again, the defaults apply
    # (the same as a fresh instance), and they give a different run.
    slave.reset()
    defaults = fmu.run(slave, 30, inputs)
    fresh = fmu.instance("fresh")
    np.testing.assert_array_equal(defaults, fmu.run(fresh, 30, inputs))
    assert not np.array_equal(defaults, first)
    for s in (slave, fresh):
        s.terminate()
        s.freeInstance()


def test_two_instances_do_not_share_state(fmu_dir, tmp_path):
    fmu = Fmu(fmu_dir, "Plant", tmp_path)
    setups = [({"q0.th1": 0.4, "qd0.th2": 0.2}, PLANT_INPUTS),
              ({f"q0.{c}": 0.0 for c in COORDINATES}, {"u.tau3": -0.5, "u.force_x": 3.0})]
    alone = []
    for params, inputs in setups:
        s = fmu.instance()
        alone.append(fmu.run(s, 40, inputs, params))
        s.terminate()
        s.freeInstance()
    a, b = fmu.instance("A"), fmu.instance("B")
    for s, (params, _) in zip((a, b), setups):
        fmu.initialize(s, params)
    rows = [[np.array(s.getReal(fmu.outputs))] for s in (a, b)]
    for k in range(40):  # alternately: A, B, A, B, ...
        for s, (_, inputs), out in zip((a, b), setups, rows):
            out.append(fmu.step(s, k, inputs))
    for got, expected in zip(rows, alone):
        np.testing.assert_array_equal(np.vstack(got), expected)
    assert not np.array_equal(alone[0], alone[1])
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_free_instance_releases_the_slave(fmu_dir, tmp_path):
    fmu = Fmu(fmu_dir, "Plant", tmp_path)
    warm = fmu.instance()  # loads the module, pinocchio, numpy caches
    fmu.run(warm, 5, PLANT_INPUTS)
    warm.terminate()
    warm.freeInstance()
    before, rss_before = live("plant", "Plant"), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for i in range(50):
        s = fmu.instance(f"P{i}")
        fmu.run(s, 5, PLANT_INPUTS)
        if i == 0:
            assert live("plant", "Plant") == before + 1  # the count sees a live slave
        s.terminate()
        s.freeInstance()
    after = live("plant", "Plant")
    grown_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss_before
    # Freed slaves are collected (they sit in reference cycles variable -> getter -> slave, so
    # they go at the next gc pass, not at once); peak RSS (KiB on Linux) does not grow by more
    # than 20 MiB over 50 instances (each holds a pinocchio model of ~0.1 MiB).
    assert after <= before, (before, after)
    assert grown_kib < 20 * 1024, grown_kib
