"""Pure-numpy core of the free-flying space robot (no FMI here).

Modules: ``robot`` (description), ``attitude``, ``kinematics``, ``dynamics`` (plant equations),
``integrator``, ``trajectory``, ``fuzzy``, ``control`` (SMC/FSMC law), ``disturbance``.
Conventions: docs/conventions.md.
"""
