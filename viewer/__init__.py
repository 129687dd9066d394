"""Viewers of recorded runs: an animated GIF (matplotlib) and an interactive 3D page (meshcat).

Robot-agnostic: what is drawn is derived from the robot's pinocchio model (``Skeleton``); the
recording's coordinate order is mapped to the model's by ``Robot``. Docs: docs/viewer.md.
"""
from .animation import AnimationInfo, animate, frame_times
from .runs import Robot, Run, load_run, run_from_columns
from .skeleton import Skeleton

__all__ = ["AnimationInfo", "Robot", "Run", "Skeleton", "animate", "frame_times", "load_run",
           "run_from_columns"]
