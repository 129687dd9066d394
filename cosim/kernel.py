"""The compiled loop: the master's communication steps run in C (cosim/_kernel.c), not Python.

A prepared call of ``cosim.fmu`` (a stepper, a getter, a setter, a gathered setter) carries a
``compiled`` attribute, a ``Compiled``: the same work as a list of ``Op`` (fmi2DoStep, one
batched fmi2Get*/fmi2Set*, the finite check of Real outputs, int <-> double conversions, slice
copies) on the same buffers, and ``fail(status, t)``, which raises what the Python call would
have raised. ``program(steppers, calls)`` joins them into one ``Program`` (None when the
extension was not built or a call has no ``compiled``, e.g. String transfers: then the Python
loop runs). ``Program.run`` runs a block of steps in one C call, with the times and step
sizes computed by the algorithm's clock in Python; the master (``cosim.execution``) records,
reports progress and checks for Ctrl-C between blocks.

The compiled extension is optional: pip builds it when a C compiler and Python's headers are
there (``setup.py``); ``AVAILABLE`` says whether it was.
"""
from __future__ import annotations

import ctypes
from ctypes import POINTER, c_int, c_long, c_size_t, c_void_p
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

#: Op kinds, as in cosim/_kernel.c.
STEP, CALL, FINITE, TO_DOUBLE, TO_INT, COPY = range(6)
#: Status the C loop reports for a non-finite value (FINITE).
NON_FINITE = -1
#: The version of cosim_run_steps' arguments this module calls (``cosim_abi`` in the C file).
ABI = 2


class Op(ctypes.Structure):
    """One operation of the C loop (``cosim_op`` in cosim/_kernel.c)."""

    _fields_ = [("kind", c_int), ("function", c_void_p), ("component", c_void_p),
                ("vr", c_void_p), ("n", c_size_t), ("target", c_void_p), ("source", c_void_p)]


def _load():
    try:
        from cosim import _kernel
    except ImportError:
        return None
    lib = ctypes.CDLL(_kernel.__file__)  # CDLL: the GIL is released while the block runs
    lib.cosim_op_size.restype = c_size_t
    if lib.cosim_op_size() != ctypes.sizeof(Op):  # pragma: no cover - a stale build
        return None
    if getattr(lib, "cosim_abi", None) is None or lib.cosim_abi() != ABI:  # pragma: no cover
        return None  # a stale build (``make kernel`` rebuilds it)
    run = lib.cosim_run_steps
    run.restype = c_long
    run.argtypes = [c_void_p, c_long, c_void_p, c_void_p, c_long, c_void_p, c_long, c_void_p,
                    POINTER(c_long), POINTER(c_int), POINTER(c_long)]
    return run


_RUN_STEPS = _load()
#: Whether the compiled extension ``cosim._kernel`` is there.
AVAILABLE = _RUN_STEPS is not None


def op(kind: int, n: int = 0, target: int | None = None, source: int | None = None,
       function: int | None = None, component: int | None = None, vr: int | None = None) -> Op:
    """An ``Op``; pointers are addresses (ints)."""
    return Op(kind, function, component, vr, n, target, source)


def address(function) -> int | None:
    """The address of a ctypes function pointer (None for any other callable: a test's fake)."""
    if not isinstance(function, ctypes._CFuncPtr):
        return None
    return ctypes.cast(function, c_void_p).value


@dataclass
class Compiled:
    """What the C loop needs of one prepared call: its ``ops`` and ``fail(status, t)``, which
    raises the exception the Python call raises for that status (``NON_FINITE``: a Real output
    came back NaN or infinite) at time ``t`` (s). ``keep`` holds the objects whose memory the
    ops point into."""

    ops: list[Op]
    fail: Callable[[int, float], None]
    keep: tuple = field(default=(), repr=False)


def around(inner: Compiled | None, before=(), after=(), fail=None, keep=()) -> Compiled | None:
    """``inner``'s ops with the ops ``before`` and ``after`` around them, failing with ``fail``
    (default ``inner.fail``); None if ``inner`` is (no compiled form)."""
    if inner is None:
        return None
    return Compiled([*before, *inner.ops, *after], fail or inner.fail, (inner, *keep))


class Program:
    """The ops of a communication step (steppers, then the exchange) as one C array."""

    def __init__(self, parts: list[Compiled], n_step_parts: int = 0):
        ops = [o for p in parts for o in p.ops]
        #: the first ``n_step_ops`` ops are the fmi2DoStep calls, the rest the exchange
        self.n_step_ops = sum(len(p.ops) for p in parts[:n_step_parts])
        self._position = c_long(0)
        self.owner = [p for p in parts for _ in p.ops]
        self.ops = (Op * max(1, len(ops)))(*ops)
        self.n_ops = len(ops)
        self.parts = parts  # the memory the ops point into stays alive
        self._failed_op, self._failed_status = c_long(0), c_int(0)

    def run(self, times: np.ndarray, sizes: np.ndarray, n_steps: int, outputs: np.ndarray,
            rows: int | None) -> int:
        """Run ``n_steps`` steps, step k from ``times[k]`` with step ``sizes[k]`` (s, float64
        arrays), copying ``outputs`` into row k of the block at address ``rows`` after step k
        (None: no rows). Returns the steps completed; if fewer than ``n_steps``, the next one
        failed: ``failure()`` says where."""
        return _RUN_STEPS(self.ops, self.n_ops, times.ctypes.data, sizes.ctypes.data, n_steps,
                          outputs.ctypes.data, len(outputs), rows, self._failed_op,
                          self._failed_status, self._position)

    def time(self, times: np.ndarray) -> float:
        """During ``run(times, ...)``: the communication point of the call in progress (s):
        ``times[k]`` during step k's fmi2DoStep calls, ``times[k + 1]`` during the exchange
        after them (as the Python loop's time)."""
        k, i = divmod(self._position.value, max(1, self.n_ops))
        return float(times[k] if i < self.n_step_ops else times[k + 1])

    def failure(self) -> tuple[Compiled, int, bool]:
        """(the failed call, its status, whether it was a stepper) of the last ``run``."""
        part = self.owner[self._failed_op.value]
        return part, self._failed_status.value, part.ops[0].kind == STEP


def program(steppers: list, calls: list) -> Program | None:
    """The ``Program`` of one communication step: every stepper, then every exchange call
    (prepared functions of ``cosim.fmu``); None if the compiled loop cannot run them (no
    extension, or a call without ``compiled``)."""
    if not AVAILABLE:
        return None
    parts = [getattr(f, "compiled", None) for f in [*steppers, *calls]]
    if any(p is None for p in parts):
        return None
    return Program(parts, len(steppers))
