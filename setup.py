"""The one compiled part of the package: the master's stepping loop, cosim/_kernel.c (docs/master.md,
"The compiled loop"). Everything else is configured in pyproject.toml.

Optional: without a C compiler or Python's headers, pip installs the package without it (a
warning, no error) and the master runs the same steps in Python.
"""
from setuptools import Extension, setup

setup(ext_modules=[Extension("cosim._kernel", ["cosim/_kernel.c"], optional=True,
                             extra_compile_args=["-O2"])])
