"""Evidence that the models and the FMUs are right, and how fast they are.

``validate`` (physics checks against ``lagrangian_oracle`` and conservation laws),
``crosscheck`` (FMI cross-check files of each FMU), ``bench`` (performance),
``libcosim_run`` (the same SSP in libcosim, the Open Simulation Platform's engine),
``interop`` (the matrix of every FMI engine we reach against our master, docs/interop.md) and
``export_cofmupy`` (the SSP as a CoFmuPy configuration, and its driver in CoFmuPy's venv).
"""
