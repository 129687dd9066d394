"""Monolithic closed loop of the four blocks, in-process, with no FMI.

The reference the co-simulation master is tested against, and the physics floor of the
benchmark. It orders a communication step exactly as the master does (cosim/algorithm.py):
at t_n read trajectory, plant and disturbance, evaluate the controller on those values, then
advance every block from t_n to t_n + h with its inputs held. Time is t0 + n h.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .config import ControllerConfig, DisturbanceConfig, PlantConfig, TrajectoryConfig
from .control import advance_twisting, integrate_error
from .disturbance import DisturbanceProfile
from .dynamics import RobotDynamics
from .integrator import PlantDomain, check_state, integrate, plant_rhs
from .trajectory import quintic


@dataclass(frozen=True)
class ClosedLoop:
    """One closed-loop case: the four blocks' configurations."""

    plant: PlantConfig = field(default_factory=PlantConfig)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    disturbance: DisturbanceProfile = field(default_factory=lambda: dataclasses.replace(
        DisturbanceConfig().profile, enabled=False))


def simulate(scenario: ClosedLoop, stop: float, step: float = 1e-3, start: float = 0.0) -> dict:
    """Run the closed loop from ``start`` to ``stop`` (s) with communication step ``step`` (s).

    Returns a dict of arrays over the N + 1 communication points: ``time`` (N+1,), and (N+1, nq)
    arrays ``q``, ``qd``, ``q_des``, ``qd_des``, ``qdd_des``, ``u`` (actuation), ``d``
    (disturbance), ``s`` (sliding surfaces), plus ``ee`` (N+1, 3) end-effector position.
    """
    n_steps = int(round((stop - start) / step))
    plant_dyn = RobotDynamics(scenario.plant.robot)
    ctrl = scenario.controller
    law = ctrl.law()
    traj = scenario.trajectory
    x = np.concatenate((scenario.plant.q0, scenario.plant.qd0)).astype(float)
    nq = len(scenario.plant.q0)
    e_int, twist = np.zeros(nq), np.zeros(nq)
    keys = ("q", "qd", "q_des", "qd_des", "qdd_des", "u", "d", "s")
    out = {k: np.empty((n_steps + 1, nq)) for k in keys}
    out["ee"] = np.empty((n_steps + 1, 3))
    out["time"] = start + step * np.arange(n_steps + 1)
    for n in range(n_steps + 1):
        t = start + n * step
        q, qd = x[:nq], x[nq:]
        q_des, qd_des, qdd_des = quintic(t, traj.q_start, traj.q_end, traj.t0, traj.tf)
        d = scenario.disturbance(t)
        u, s = law.output(q, qd, q_des, qd_des, qdd_des, e_int, twist)
        for k, v in zip(keys, (q, qd, q_des, qd_des, qdd_des, u, d, s)):
            out[k][n] = v
        out["ee"][n] = plant_dyn.end_effector_position(q)
        if n == n_steps:
            break
        x_prev = x
        x = integrate(plant_rhs, t, x, u + d, step, scenario.plant.max_step, plant_dyn,
                      PlantDomain(plant_dyn.angles))
        check_state(x, t + step, x_prev)
        twist = advance_twisting(twist, s, step, ctrl.mode, ctrl.reaching)
        e_int = integrate_error(e_int, q_des - q, step)
    return out
