"""Evidence that the models and the FMUs are right, and how fast they are.

``validate`` (physics checks against ``lagrangian_oracle`` and conservation laws),
``crosscheck`` (FMI cross-check files of each FMU), ``bench`` (performance),
``libcosim_run`` (the same SSP in libcosim, the Open Simulation Platform's engine).
"""
