"""The variants of the system (docs/architecture.md, glossary): the paper's six closed-loop cases (Section 5): FSMC or SMC, nominal, disturbed or with
the parametric change, as parameter values per block, and the monolithic twin of each case.

The names are the FMU parameter names (``spacerobot.config``); ``fmus.system`` writes these
values as the SSP parameter sets (.ssv) of systems/SpaceRobot/, so every runner (our master,
libcosim, the monolithic reference) reads the same case.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import config as cfg
from . import robot
from .simulation import ClosedLoop

#: Horizon of every case (s): the 20 s manoeuvre plus 10 s of hold, the window of the
#: steady-state bounds. The paper does not state the horizon of its ITAE; with the fitted
#: deviation the nominal errors are gone (e ~ exp(-0.63 t)) well before 20 s, so the nominal
#: rows barely depend on it, the disturbance rows grow with it (docs/reproduction.md).
STOP_TIME = 30.0
STEP = 1e-3

#: Initial deviation of the plant from the start of the desired trajectory, q0 = Q_START + this
#: (paper order, m and rad). The paper does not give it. Fitted to the FSMC-nominal row of
#: Table 4 only (``python -m study.fit``): there each error obeys the same linear ODE, so
#: ITAE_i = K |dev_i| with K = 2.0012 s^2 at 30 s, and dev_i = Table4_i / K_i (4 digits).
#: The sign is not identifiable from that row; we take every deviation positive (the plant
#: starts above the start of the manoeuvre); the other rows change by a few % with the sign
#: (docs/reproduction.md, "Initial deviation").
INITIAL_DEVIATION = np.array([0.02525, 0.07576, 0.05047, 0.02874, 0.02086, 0.0141, 0.02203,
                              0.08809, 0.04406])

PAPER_VARIANTS = ("fsmc-nominal", "smc-nominal", "fsmc-disturbance", "smc-disturbance",
         "fsmc-parametric", "smc-parametric")
DEFAULT_VARIANT = "fsmc-nominal"


#: Cases of a robot other than the paper's: both laws, nominal conditions, no deviation.
GENERIC_VARIANTS = ("fsmc", "smc")


def of_robot(desc: robot.RobotDescription | None = None) -> tuple[str, ...]:
    """The cases of a robot: the paper's six for the paper's robot (and task) or a robot file
    whose [task] says ``cases = "paper"`` (the paper's arm as URDF), else GENERIC_VARIANTS."""
    paper = robot.nominal()
    if desc is None or (desc == paper and desc.task == paper.task):
        return PAPER_VARIANTS
    return PAPER_VARIANTS if desc.task.get("cases") == "paper" else GENERIC_VARIANTS


def variant_parameters(case: str, deviation=INITIAL_DEVIATION,
                    desc: robot.RobotDescription | None = None) -> dict[str, dict]:
    """Parameter values per component of one case. Every case states the same names, so
    applying any one parameter set fully determines what differs between cases. A generic
    case (GENERIC_VARIANTS) sets only the law and switches the disturbance off."""
    if case in GENERIC_VARIANTS:
        return {"Controller": {"mode": case.upper()}, "Disturbance": {"enabled": False}}
    mode, variant = case.split("-")
    desc = desc or robot.nominal()
    plant_robot = robot.parametric_change(desc) if variant == "parametric" else desc
    plant = {k: v for k, v in plant_robot.to_parameters().items()
             if k.startswith(("base.mass", "base.I", "link3.mass", "link3.I"))}
    q0 = cfg.PlantConfig(robot=desc).q0 + np.asarray(deviation)
    plant.update(cfg.vector_parameters("q0", q0, [c.name for c in desc.coordinates()]))
    return {
        "Trajectory": cfg.TrajectoryConfig(robot=desc).to_parameters(),
        "Plant": plant,
        "Controller": {"mode": mode.upper()},
        "Disturbance": {"enabled": variant == "disturbance"},
    }


def closed_loop(case: str, deviation=INITIAL_DEVIATION,
             desc: robot.RobotDescription | None = None) -> ClosedLoop:
    """The monolithic twin of one case (``spacerobot.simulation``): each block's FMU defaults
    (those of FMUs built for ``desc``, default the paper's robot) overridden by the case's
    parameter sets, exactly as a master applies the .ssv files."""
    params = variant_parameters(case, deviation, desc)
    if desc is not None and case in GENERIC_VARIANTS:
        return ClosedLoop(
            plant=cfg.PlantConfig(robot=desc), trajectory=cfg.TrajectoryConfig(robot=desc),
            controller=cfg.ControllerConfig(mode=case.upper(), model=desc),
            disturbance=dataclasses.replace(cfg.DisturbanceConfig(robot=desc).profile,
                                            enabled=False))

    def merged(defaults: dict, block: str) -> dict:
        return {**defaults, **params[block]}

    desc = desc or robot.nominal()
    return ClosedLoop(
        plant=cfg.PlantConfig.from_parameters(
            merged(cfg.PlantConfig(robot=desc).to_parameters(), "Plant"), desc),
        trajectory=cfg.TrajectoryConfig.from_parameters(
            merged(cfg.TrajectoryConfig(robot=desc).to_parameters(), "Trajectory"), desc),
        controller=cfg.ControllerConfig.from_parameters(
            merged(cfg.ControllerConfig(model=desc).to_parameters(), "Controller"), desc),
        disturbance=cfg.DisturbanceConfig.from_parameters(
            merged(cfg.DisturbanceConfig(robot=desc).to_parameters(), "Disturbance"), desc).profile)
