"""The interop matrix: every FMI engine we can reach, run on one SSP, measured against our master.

    python -m verification.interop [--ssp S] [--variant V] [--stop 20] [--step 1e-3] [--short 2]
                                   [--cofmupy-venv build/venv-cofmupy] [--out docs/interop.md]
                                   [--native-ssp build/native/SpaceRobot.ssp]
                                   [--host build/hosts/fmi2host]
    python -m verification.interop export cofmupy [--ssp S] [--variant V] [--out build/cofmupy]
    python -m verification.interop export c-host [--ssp S] [--variant V] [--out build/c-host]
    python -m verification.interop setup-cofmupy [VENV]     # CoFmuPy's own venv, from PyPI

The first form runs case ``C`` (default ``fsmc-nominal``) in every engine below for ``stop``
seconds at ``step``, prints each run's wall time as it goes (the machine may be shared: the
times are what this run measured) and writes the matrix as Markdown; every cell is computed
here. The engines:

``master``        our master, Gauss-Seidel by direct feedthrough (``cosim.simulate``): the
                  reference of every difference.
``jacobi``        our master's Jacobi schedule: ``cosim.simulate(..., algorithm="jacobi")``.
``libcosim``      libcosim through libcosimpy, the SSP unchanged.
``fmpy``          ``fmpy.ssp.simulate_ssp(ssp, stop_time, step_size)``, as a user calls it.
``fmpy+set``      the documented call with ``parameter_set=``: the case's bindings as one fmpy
                  ParameterSet (names ``Component.variable``), String values through a
                  String-capable ``set_value`` for the duration of the call (fmpy's own raises
                  "Unsupported type: String").
``cofmupy``       CoFmuPy in its own venv, ``Coordinator().start(<exported JSON>)``.
``cofmupy+api``   CoFmuPy with the workaround for what its JSON cannot express
                  (``verification.export_cofmupy``).
``c-host``        the C host tests/hosts/fmi2host.c in system mode (``--system PLAN``, under
                  ``env -i``) with the native FMUs of ``--native-ssp``, from the plan
                  ``verification.export_chost`` lowers from the SSD; if both were built (else
                  the row says what is missing). Its reference is our master with the same
                  native FMUs.

One module per part: ``runs`` (what an engine returns, how two runs are compared), one adapter
per engine (``master``: master and jacobi, ``libcosim``, ``fmpy_ssp``, ``cofmupy``, ``c_host``),
``venv`` (CoFmuPy's venv), ``matrix`` (the runs, each cell's analysis and the Markdown page) and
``__main__`` (the command line). The package re-exports their public names: callers and
docs/interop.md use ``verification.interop.NAME``.
"""
from __future__ import annotations

from .c_host import c_host, run_c_host
from .cofmupy import _cofmupy, cofmupy_orders, integral_gain_off, integral_off, run_cofmupy
from .fmpy_ssp import (fmpy_parameter_set, fmpy_spies, fmpy_typed_values, run_fmpy,
                       ssp_with_default)
from .libcosim import run_libcosim
from .master import run_jacobi, run_master
from .matrix import COLUMNS, USAGE, Matrix, add_c_host, build
from .runs import (COMPARED, DEFAULT_HOST, DEFAULT_NATIVE_SSP, DEFAULT_OUT, DEFAULT_SSP,
                   DEFAULT_VENV, ROOT, SAME, EngineUnavailable, Run, aligned, case_system,
                   difference, first_common, fmt)
from .venv import COFMUPY_REQUIREMENTS, cofmupy_python, cofmupy_requirements, ensure_cofmupy_venv

__all__ = [
    "COFMUPY_REQUIREMENTS", "COLUMNS", "COMPARED", "DEFAULT_HOST", "DEFAULT_NATIVE_SSP",
    "DEFAULT_OUT", "DEFAULT_SSP", "DEFAULT_VENV", "ROOT", "SAME", "USAGE", "EngineUnavailable",
    "Matrix", "Run", "add_c_host", "aligned", "build", "c_host", "case_system",
    "cofmupy_orders", "cofmupy_python", "cofmupy_requirements", "difference",
    "ensure_cofmupy_venv", "first_common", "fmpy_parameter_set", "fmpy_spies",
    "fmpy_typed_values", "fmt", "integral_gain_off", "integral_off", "run_c_host",
    "run_cofmupy", "run_fmpy", "run_jacobi", "run_libcosim", "run_master", "ssp_with_default",
]
