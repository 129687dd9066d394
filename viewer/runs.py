"""Recorded runs and the robot that moves in them.

A run is what ``python -m cosim run`` records (read with ``cosim.recorder.read_csv``): a
``time`` column, the plant's configuration ``Plant.q.<coordinate>`` and, when recorded, the
reference ``Trajectory.q_des.<coordinate>``, one column per coordinate in the recording's
order. The coordinates are taken in the order of the columns; which model joint each drives is
the robot's business (``Robot.order``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from cosim.recorder import read_csv

from .skeleton import Skeleton

Q_PREFIX = "Plant.q."             # actual configuration columns
Q_DES_PREFIX = "Trajectory.q_des."  # desired configuration columns


@dataclass(frozen=True)
class Run:
    """One recorded run.

    Attributes
    ----------
    label : str
        Name shown in the viewers (e.g. ``fsmc-nominal``).
    time : ndarray, shape (T,)
        Sample times (s), increasing.
    q : ndarray, shape (T, nq)
        Configuration in the recording's coordinate order (m, rad).
    q_des : ndarray, shape (T, nq), or None
        Desired configuration, same order, if it was recorded.
    coordinates : tuple of str
        The coordinate names (column suffixes).
    """

    label: str
    time: np.ndarray
    q: np.ndarray
    q_des: np.ndarray | None
    coordinates: tuple[str, ...]

    def indices(self, times) -> np.ndarray:
        """Index of the last sample at or before each of ``times`` (s), clipped to the run."""
        i = np.searchsorted(self.time, np.asarray(times, dtype=float) + 1e-9 * (
            1.0 + abs(self.time[-1])), side="right") - 1
        return np.clip(i, 0, len(self.time) - 1)


def sample_times(runs: list[Run], step: float) -> np.ndarray:
    """Times (s) from the earliest start to the latest end of ``runs``, every ``step`` s
    (> 0), the last one at the end."""
    t0, t1 = min(r.time[0] for r in runs), max(r.time[-1] for r in runs)
    times = t0 + np.arange(int(np.floor((t1 - t0) / step + 1e-9)) + 1) * step
    return times if np.isclose(times[-1], t1) else np.append(times, t1)


def run_from_columns(columns: Mapping[str, np.ndarray], label: str, source: str = "run") -> Run:
    """Build a Run from ``{column: array}`` (as ``read_csv`` returns); ``source`` names it in
    errors. Raises ValueError (one line) when the configuration columns are missing or bad."""
    if "time" not in columns:
        raise ValueError(f"{source}: no 'time' column")
    names = tuple(c[len(Q_PREFIX):] for c in columns if c.startswith(Q_PREFIX))
    if not names:
        raise ValueError(f"{source}: no {Q_PREFIX}* columns (record the plant's configuration)")
    time = np.asarray(columns["time"], dtype=float)
    q = np.column_stack([columns[Q_PREFIX + n] for n in names]).astype(float)
    des = [Q_DES_PREFIX + n for n in names]
    q_des = (np.column_stack([columns[c] for c in des]).astype(float)
             if all(c in columns for c in des) else None)
    if len(time) < 1 or not np.all(np.isfinite(time)) or np.any(np.diff(time) <= 0):
        raise ValueError(f"{source}: 'time' must be finite and increasing ({len(time)} samples)")
    for name, values in (("Plant.q", q), ("Trajectory.q_des", q_des)):
        if values is not None and not np.all(np.isfinite(values)):
            row, col = np.argwhere(~np.isfinite(values))[0]
            raise ValueError(f"{source}: {name}.{names[col]} = {float(values[row, col])!r} at "
                             f"t = {time[row]:g} s: must be finite")
    return Run(label, time, q, q_des, names)


def load_run(path: Path | str, label: str | None = None) -> Run:
    """Read a recorded CSV (``python -m cosim run``) as a Run labelled with its file stem."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        columns = read_csv(path)
    except ValueError as exc:  # numpy's message does not name the file
        raise ValueError(f"{path}: not a recorded run CSV ({exc})") from None
    return run_from_columns(columns, label or path.stem, str(path))


class Robot:
    """A Skeleton together with the map from a recording's coordinate order to the model's.

    Parameters
    ----------
    skeleton : Skeleton
        The drawable model.
    order : array of int, optional
        ``q_model = q_recorded[order]``; default the identity.
    """

    def __init__(self, skeleton: Skeleton, order=None):
        self.skeleton = skeleton
        nq = skeleton.model.nq
        self.order = np.arange(nq) if order is None else np.asarray(order, dtype=int)
        if sorted(self.order.tolist()) != list(range(nq)):
            raise ValueError(f"order = {self.order.tolist()}: not a permutation of 0..{nq - 1}")

    @classmethod
    def from_description(cls, desc=None) -> "Robot":
        """The robot of a ``spacerobot.robot.RobotDescription`` (default: the paper's), with
        the core's own coordinate order (``RobotDynamics.model_order``) and, for a URDF arm,
        its visual meshes (``viewer.meshes.urdf_meshes``)."""
        from spacerobot import robot as robot_mod
        from spacerobot.dynamics import RobotDynamics

        from .meshes import urdf_meshes
        desc = desc if desc is not None else robot_mod.nominal()
        dyn = RobotDynamics(desc)
        first_ee = dyn.model.frames[dyn.ee_frame].name  # several arms: the first arm's
        return cls(Skeleton(dyn.model, first_ee, urdf_meshes(desc, dyn.model)), dyn.model_order)

    def model_q(self, q) -> np.ndarray:
        """Configurations in model order, for ``q`` of shape (nq,) or (T, nq) in recorded order."""
        return np.asarray(q, dtype=float)[..., self.order]

    def end_effector_paths(self, run: Run, samples: int):
        """End-effector paths of ``run`` at up to ``samples`` evenly spread samples.

        Returns ``(time, actual, desired)``: shapes (K,), (K, 3) and (K, 3) or None when the
        run has no reference (s; m, world frame)."""
        idx = np.unique(np.linspace(0, len(run.time) - 1, min(samples, len(run.time)))
                        .astype(int))
        sk = self.skeleton
        desired = (sk.end_effector_path(self.model_q(run.q_des[idx]))
                   if run.q_des is not None else None)
        return run.time[idx], sk.end_effector_path(self.model_q(run.q[idx])), desired

    def check(self, run: Run) -> None:
        """Raise ValueError unless ``run`` has one coordinate per model coordinate."""
        nq = self.skeleton.model.nq
        if run.q.shape[1] != nq:
            raise ValueError(f"{run.label}: {run.q.shape[1]} {Q_PREFIX}* columns "
                             f"({', '.join(run.coordinates)}) but the robot has nq = {nq}")
