"""A bare fmpy instance of one FMU, for tests that drive the FMI calls themselves."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

H = 1e-3  # communication step of these tests (s)


class Fmu:
    """One extracted FMU: instantiate as many instances as wanted from one folder."""

    def __init__(self, fmu_dir: Path, name: str, tmp_path: Path):
        path = str(fmu_dir / f"{name}.fmu")
        self.name = name
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.valueReference for v in self.md.modelVariables
                        if v.causality == "output"]
        self.folder = extract(path, unzipdir=str(tmp_path / name))

    def instance(self, instance_name=None) -> FMU2Slave:
        """A new instance, instantiated with logging on."""
        slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.folder,
                          modelIdentifier=self.name, instanceName=instance_name or self.name)
        slave.instantiate(loggingOn=True)
        return slave

    def set(self, slave, values: dict) -> None:
        """Set Reals by name."""
        for key, value in values.items():
            slave.setReal([self.vr[key]], [value])

    def initialize(self, slave, parameters=None) -> None:
        """Setup at t = 0, set ``parameters`` in Initialization Mode, leave it."""
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        self.set(slave, parameters or {})
        slave.exitInitializationMode()

    def step(self, slave, k: int, inputs=None) -> np.ndarray:
        """Set the inputs, step from k H over H (time t0 + k H), return the outputs."""
        self.set(slave, inputs or {})
        slave.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        return np.array(slave.getReal(self.outputs))

    def steps(self, slave, first: int, n: int, inputs=None) -> np.ndarray:
        """Steps first .. first + n - 1 with the same inputs; the outputs after each."""
        return np.array([self.step(slave, k, inputs) for k in range(first, first + n)])

    @staticmethod
    def close(*slaves) -> None:
        """Terminate and free instances."""
        for slave in slaves:
            slave.terminate()
            slave.freeInstance()


def assert_free_flight_conserves(plant_fmu, coordinates, stop: float, rates=None,
                                 tolerance: float = 1e-9) -> None:
    """The Plant FMU alone, no input, every coordinate moving (``rates``: default alternating
    0.05 ... 0.25 per coordinate): linear and angular momentum and kinetic energy stay constant
    to ``tolerance`` relative over ``stop`` seconds (RK4 at 1 ms conserves them to ~1e-13,
    docs/validation.md)."""
    import numpy as np
    from fmpy import simulate_fmu

    rates = rates or {f"qd0.{c.name}": 0.05 * (k % 5 + 1) * (-1) ** k
                      for k, c in enumerate(coordinates)}
    res = simulate_fmu(str(plant_fmu), stop_time=stop, output_interval=min(1e-2, stop / 100),
                       start_values=rates,
                       output=[f"momentum.{a}" for a in "xyz"]
                       + [f"angular_momentum.{a}" for a in "xyz"] + ["kinetic_energy"])
    for name in res.dtype.names[1:]:
        v = res[name]
        scale = max(np.max(np.abs(v)), 1e-12)
        assert np.max(np.abs(v - v[0])) <= tolerance * scale, name
    assert res["kinetic_energy"][0] > 0.0
