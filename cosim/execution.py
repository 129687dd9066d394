"""The execution: an SSP system's FMUs, checked, planned and run with an algorithm and a recorder.

``CoSimulation(system, record, algorithm)`` loads every FMU's model description, refuses every
inconsistency between the system description and the FMUs before anything runs
(``cosim.checks``: unknown variables, causality, type and unit mismatches, parameter values of
the wrong type, values for connected inputs, connections into fixed parameters), lets the
algorithm order the FMUs (Gauss-Seidel refuses an algebraic loop), plans the data
(``cosim.transfer``) and attaches FMUs and transfers to the algorithm. ``run`` then initializes
through the algorithm, records the row of t0, and per communication step calls the algorithm's
steppers (fmi2DoStep on every FMU), its exchange and the recorder (``cosim.recorder.Recorder``).

Failures end the run with the rows so far kept and a status handed to the recorder:
an FMI call worse than fmi2Warning (``FmiError``), a Real output that comes back NaN or
infinite (``NonFiniteOutput``: the FMU whose *output* went bad is named, not the one that
would have received it), the recorder's own failure (``RecordingError``, e.g. a full disk) or
Ctrl-C or SIGTERM (``Interrupted``: the run stops at the next communication point, so an FMU is
never interrupted inside a call). The FMUs are freed and their extraction folders removed in every
case.
"""
from __future__ import annotations

import math
import signal
import threading
from typing import Callable

import numpy as np

from . import kernel
from .algorithm import Algorithm, algorithm_named
from .checks import check_against_models, typed_texts
from .fmu import FmuInstance, SimulationError
from .fmulog import LogOptions, RunLog, debug_categories, log_options
from .recorder import Recorder, check_recorder
from .ssd import SystemDescription, SystemDescriptionError
from .transfer import Transfers

#: More communication steps than this in one run are refused up front (bounded work).
MAX_STEPS = 10**9
#: The loops that can run the communication steps (``CoSimulation.run``).
LOOPS = ("auto", "compiled", "python")


class RecordingError(SimulationError):
    """The recorder failed (for example the disk is full)."""

    reason = "recorder"

    def __init__(self, time: float | None, error: OSError):
        super().__init__(None, "record", time, what=f"writing the results failed: {error}")


class Interrupted(KeyboardInterrupt):
    """The user pressed Ctrl-C (or the process got SIGTERM); the run stopped at communication
    point ``time`` (s). ``signal`` is the signal's number.

    A KeyboardInterrupt, so code that catches Exception (a campaign storing failed samples)
    lets it through, as any Ctrl-C."""

    reason = "interrupted"
    component = None
    function = "run"

    def __init__(self, time: float, signum: int = signal.SIGINT):
        super().__init__(time)
        self.time, self.signal = time, signum
        self.notes: list[str] = []

    def __str__(self) -> str:
        cause = ("interrupted by the user" if self.signal == signal.SIGINT
                 else f"stopped by {signal.Signals(self.signal).name}")
        return f"{cause} at t = {self.time:.9g} s" + "".join(f"; {n}" for n in self.notes)


class _Signals:
    """While active: the first of ``signums`` (SIGINT: Ctrl-C; SIGTERM if asked for) sets
    ``received`` to its number, and the loop stops at the next communication point (an FMU is
    never interrupted inside a call); a second one raises KeyboardInterrupt at once. Installed
    only in the main thread and only over the default handlers (a program's own handler, or a
    SIGINT that a pool worker ignores, is left alone)."""

    DEFAULT = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}

    def __init__(self, signums):
        self.signums = tuple(signums)

    def __enter__(self):
        self.received = 0
        self._previous = {}
        if threading.current_thread() is threading.main_thread():
            for signum in self.signums:
                if signal.getsignal(signum) is self.DEFAULT[signum]:
                    self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def _handler(self, signum, frame):
        if self.received:
            raise KeyboardInterrupt
        self.received = signum

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        return False


def check_run_arguments(start: float, stop: float, step: float) -> None:
    """Raise ValueError unless start, stop and step (s) are finite, step > 0, stop > start,
    stop - start a whole number of steps, at most MAX_STEPS of them, and the step large enough
    to be resolved at the magnitude of the times."""
    for name, value in (("start", start), ("stop", stop), ("step", step)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise ValueError(f"{name} = {value!r}: must be a finite number of seconds")
    if step <= 0:
        raise ValueError(f"step = {step!r}: must be > 0 s")
    if stop <= start:
        raise ValueError(f"stop = {stop!r}: must be > start = {start!r} s")
    steps = (stop - start) / step
    if not math.isfinite(steps) or steps > MAX_STEPS:
        raise ValueError(f"stop - start = {stop - start!r} s in steps of {step!r} s is "
                         f"{steps:.3g} steps; more than {MAX_STEPS:.0e} are refused")
    scale = max(abs(start), abs(stop))
    if abs((scale + step) - scale - step) > 1e-6 * step:
        raise ValueError(f"step = {step!r} s is below the resolution of a double at "
                         f"t = {scale!r} s")
    if abs(steps - round(steps)) > 1e-6:
        raise ValueError(f"stop - start = {stop - start!r} s is not a whole number of "
                         f"steps of {step!r} s")


class CoSimulation:
    """A ready-to-run co-simulation of a system description.

    Parameters
    ----------
    system : SystemDescription
        From ``cosim.ssd.read_system_description``.
    record : list of str, optional
        ``"Component.variable"`` outputs to record; default: every numeric (Real, Integer,
        Enumeration, Boolean) output of every FMU. String outputs can be connected but not
        recorded (the recorders take rows of numbers).
    algorithm : str or Algorithm
        ``"gauss-seidel"`` (default) or ``"jacobi"``, see ``cosim.algorithm``.
    log : str, dict or LogOptions, optional
        What of the FMUs' logs reaches the console and which categories they log
        (``cosim.fmulog.log_options``: ``"warning"``, the default, ``"info"``, ``"error"``,
        ``"none"``, ``"info:logStatusWarning,logAll"``). Whatever it says, every warning and
        error is counted and kept in the run's status, and ``fmu_log`` holds the last run's
        ``RunLog``.
    """

    #: The loop ``run`` uses by default (``LOOPS``).
    loop = "auto"

    def __init__(self, system: SystemDescription, record: list[str] | None = None,
                 algorithm: str | Algorithm = "gauss-seidel",
                 log: str | dict | LogOptions | None = None):
        self.algorithm = algorithm_named(algorithm)
        self.log_options = log_options(log)
        self.fmu_log: RunLog | None = None
        self.fmus: dict[str, FmuInstance] = {}
        problems = []
        for name, comp in system.components.items():
            try:
                self.fmus[name] = FmuInstance(name, comp.source)
            except ValueError as exc:
                problems.append(f"component {name}: {exc}")
        if not problems:
            system, problems = typed_texts(system, self.fmus)
            problems += check_against_models(system, self.fmus)
        self.system = system
        if problems:
            raise SystemDescriptionError(problems)
        categories, problems = debug_categories(
            self.log_options, {name: fmu.log_categories for name, fmu in self.fmus.items()})
        if problems:
            raise ValueError("; ".join(problems))
        for name, fmu in self.fmus.items():
            fmu.debug_categories = categories[name]
        self.order = self.algorithm.order(system, self.fmus)
        self.transfers = Transfers(system, self.fmus, self.order, record)
        self.algorithm.attach(self.fmus, self.order, self.transfers)

    # what the plan decided (``cosim.transfer.Transfers``), for callers and tests
    columns = property(lambda self: self.transfers.columns,
                       doc="Every numeric output read, ``Component.variable``, in order.")
    units = property(lambda self: self.transfers.units, doc="The unit of each column.")
    outputs = property(lambda self: self.transfers.outputs,
                       doc="The values of ``columns`` at the current communication point.")
    strings = property(lambda self: self.transfers.strings,
                       doc="The String outputs read (bytes), ``string_columns`` order.")
    string_columns = property(lambda self: self.transfers.string_columns)
    record_columns = property(lambda self: self.transfers.record_columns,
                              doc="The recorded columns, in the recorder's order.")
    record_units = property(lambda self: self.transfers.record_units)

    # -- running ---------------------------------------------------------------------------
    def initialize(self, start: float, stop: float) -> None:
        """Bring every FMU to the end of initialization (the algorithm's ``initialize``, with
        each component's parameter set)."""
        self.algorithm.initialize(start, stop, {name: comp.parameters for name, comp
                                                in self.system.components.items()})

    def exchange(self) -> None:
        """Read outputs and set inputs at the current communication point (after
        ``initialize``: the algorithm's exchange)."""
        self.algorithm.exchange()

    def run(self, stop: float | None = None, step: float | None = None,
            start: float | None = None, recorder: Recorder | None = None,
            progress: Callable[[int, int], None] | None = None,
            signals: tuple = (signal.SIGINT,), loop: str | None = None):
        """Initialize, run from start to stop with a fixed step, record, free the FMUs.

        Defaults come from the SSD's DefaultExperiment. On a failure (SimulationError) or one
        of ``signals`` (Interrupted; the command line adds SIGTERM, a library caller in a pool
        may prefer the default of its SIGTERM) the recorder is closed with ``complete = False``
        and what happened, who failed and when, then the exception is raised. ``progress(n,
        n_steps)`` is called after communication step n, at least once per block of
        ``_RowBlock.BLOCK_ROWS`` steps and at the end. ``loop`` (``LOOPS``, default the
        attribute ``loop``, ``"auto"``): ``"compiled"`` runs the steps in C (``cosim.kernel``;
        ValueError if it cannot), ``"python"`` in Python, ``"auto"`` compiled when it can; both
        make the same calls with the same numbers, and the status says which ran. Returns the
        recorder.
        """
        loop = self.loop if loop is None else loop
        self._check_loop(loop)
        exp = self.system.experiment
        start = exp.start_time if start is None else start
        stop = exp.stop_time if stop is None else stop
        step = exp.step_size if step is None else step
        check_run_arguments(start, stop, step)
        if recorder is not None:
            check_recorder(recorder)
        clock = self.algorithm.clock(start, step)
        n_steps = int(round((stop - start) / step))
        if recorder is not None:
            recorder.open(self.record_columns, self.record_units)
        status = {"complete": False, "algorithm": self.algorithm.name, "start": start,
                  "stop": stop, "step": step}
        at = _Position(clock.time(0))
        journal = self.fmu_log = RunLog(self.log_options, lambda: at.t)
        for fmu in self.fmus.values():
            fmu.journal = journal
        rows = None if recorder is None else _RowBlock(
            recorder, self.outputs, None if self.transfers.record_all
            else self.transfers.record_index)
        failure: SimulationError | Interrupted | None = None
        with _Signals(signals) as signals:
            try:
                self.initialize(start, stop)
                self.algorithm.exchange()
                program = self._program(loop)
                status["loop"] = "python" if program is None else "compiled"
                if program is None:
                    self._python_steps(at, n_steps, clock, rows, progress, signals)
                else:
                    times = np.empty(_RowBlock.BLOCK_ROWS + 1)
                    journal.time = lambda: program.time(times)
                    self._compiled_steps(program, at, n_steps, clock, rows, progress, signals,
                                         times)
                status["complete"] = True
            except (SimulationError, KeyboardInterrupt) as exc:
                # a second Ctrl-C raises inside an FMU call, which then fails: still the user's
                interrupted = signals.received or isinstance(exc, KeyboardInterrupt)
                failure = exc if isinstance(exc, Interrupted) or not interrupted \
                    else Interrupted(at.last, signals.received or signal.SIGINT)
                if isinstance(failure, SimulationError) and (
                        failure.time is None or failure.function not in ("fmi2DoStep",
                                                                         "record")):
                    failure.time = at.t  # the communication point at which the call failed
                status.update(reason=failure.reason, failed_component=failure.component,
                              function=failure.function, time=failure.time,
                              message=str(failure), interrupted=isinstance(failure, Interrupted))
                if isinstance(failure, Interrupted):
                    status["signal"] = signal.Signals(failure.signal).name
                if failure is not exc:
                    raise failure from exc
                raise
            finally:
                status["last_time"] = at.last
                journal.time = lambda: at.t
                try:
                    self._finish(recorder, rows, status, failure, journal)
                finally:
                    for line in journal.summary():
                        journal.print(line)
        return recorder

    def _check_loop(self, loop: str) -> None:
        """ValueError, before anything runs, for an unknown ``loop`` or a compiled loop that
        cannot run this system."""
        if loop not in LOOPS:
            raise ValueError(f"loop = {loop!r}: must be one of {', '.join(LOOPS)}")
        if loop == "compiled" and not kernel.AVAILABLE:
            raise ValueError("loop = 'compiled': the extension cosim._kernel was not built (pip "
                             "builds it when a C compiler and Python's headers are installed)")
        if loop == "compiled" and self.string_columns:
            raise ValueError("loop = 'compiled': this system moves String values, which only "
                             "the Python loop transfers")

    def _program(self, loop: str) -> kernel.Program | None:
        """The compiled loop's program of the bound calls, or None for the Python loop."""
        if loop == "python":
            return None
        program = kernel.program([step for _, step in self.algorithm.steppers],
                                 [call for _, _, call in self.algorithm.calls])
        if program is None and loop == "compiled":  # pragma: no cover - checked up front
            raise ValueError("loop = 'compiled': a prepared call of this system has no "
                             "compiled form")
        return program

    def _python_steps(self, at: _Position, n_steps: int, clock, rows, progress, signals) -> None:
        """The communication steps in Python: per step every fmi2DoStep, then the exchange."""
        keep = None if rows is None else rows.keep
        calls = [call for _, _, call in self.algorithm.calls]
        steps = [step for _, step in self.algorithm.steppers]
        time_at, step_size = clock.time, clock.step_size
        t = at.t
        for n in range(n_steps + 1):
            if keep is not None:
                keep(t)
            at.last = t
            if progress is not None:
                progress(n, n_steps)
            if n == n_steps:
                break
            if signals.received:
                raise Interrupted(t, signals.received)
            h = step_size(n)
            for step in steps:
                step(t, h)
            t = at.t = time_at(n + 1)
            for call in calls:
                call()

    def _compiled_steps(self, program: kernel.Program, at: _Position, n_steps: int, clock, rows,
                        progress, signals, times: np.ndarray) -> None:
        """The same steps in C, a block of rows at a time (``cosim.kernel``); the times, the
        rows, progress and signals are handled here between blocks. ``times`` holds a block's
        communication points (BLOCK_ROWS + 1), which the FMU log reads its times from."""
        size = _RowBlock.BLOCK_ROWS
        sizes = np.empty(size)
        time_at, step_size = clock.time, clock.step_size
        if rows is not None:
            rows.keep(at.t)
        at.last = at.t
        if progress is not None:
            progress(0, n_steps)
        n = 0
        while n < n_steps:
            if signals.received:
                raise Interrupted(at.t, signals.received)
            m = min(n_steps - n, size if rows is None else rows.free())
            times[:m + 1] = [time_at(n + k) for k in range(m + 1)]
            sizes[:m] = [step_size(n + k) for k in range(m)]
            done = program.run(times, sizes, m, self.outputs,
                               None if rows is None else rows.next_row())
            n += done
            at.t = at.last = float(times[done])
            if rows is not None:
                rows.took(times[1:done + 1])
            if progress is not None:
                progress(n, n_steps)
            if done < m:
                part, status, stepper = program.failure()
                if not stepper:  # the FMUs had stepped: the exchange of t_n+1 failed
                    at.t = float(times[done + 1])
                part.fail(status, float(times[done]))
                raise SimulationError(None, "run", at.t, what=f"the compiled loop stopped "
                                      f"with status {status} and no error")  # pragma: no cover

    def _finish(self, recorder, rows, status: dict, failure, journal: RunLog) -> None:
        """Free the FMUs, then hand the last rows to the recorder and close it with the status
        and the FMUs' log (``RunLog.status``); a recorder error is raised as RecordingError, or
        noted on the failure already on its way."""
        try:
            self.close()
        finally:
            status.update(journal.status())
            if recorder is not None:
                problems = []
                try:
                    rows.flush()
                except RecordingError as exc:
                    problems.append(exc)
                try:
                    recorder.close(status)
                except OSError as exc:
                    problems.append(RecordingError(status["last_time"], exc))
                if problems and failure is None:
                    raise problems[0]
                if failure is not None:
                    failure.notes += [f"also, {p.what}" for p in problems]

    def close(self) -> None:
        """Terminate and free every FMU instance."""
        for fmu in self.fmus.values():
            fmu.close()


class _Position:
    """Where a run is: ``t``, the communication point reached (s); ``last``, the time of the
    last row kept (s)."""

    __slots__ = ("t", "last")

    def __init__(self, t: float):
        self.t = self.last = t


class _RowBlock:
    """The rows of the last communication points, kept in a preallocated block of
    ``BLOCK_ROWS`` rows and handed to the recorder together (``record_block``, or ``record``
    per row for a recorder without it). ``keep(t)`` copies ``outputs`` (a plain copy, ~0.4 us);
    the choice of the recorded columns (``index``, None for all) is made per block."""

    BLOCK_ROWS = 256

    def __init__(self, recorder, outputs: np.ndarray, index: np.ndarray | None):
        self.recorder, self.outputs, self.index = recorder, outputs, index
        self.times = np.empty(self.BLOCK_ROWS)
        self.block = np.empty((self.BLOCK_ROWS, len(outputs)))
        self.views = list(self.block)
        self.pending = 0
        self.hand = recorder.record_block

    def keep(self, t: float) -> None:
        """Keep the row of communication point ``t`` (s): the current ``outputs``."""
        i = self.pending
        self.times[i] = t
        np.copyto(self.views[i], self.outputs)
        self.pending = i + 1
        if i + 1 == self.BLOCK_ROWS:
            self.flush()

    def free(self) -> int:
        """Rows left in the block."""
        return self.BLOCK_ROWS - self.pending

    def next_row(self) -> int:
        """The address of the next free row (the compiled loop writes rows there)."""
        return self.block.ctypes.data + self.pending * self.block.strides[0]

    def took(self, times: np.ndarray) -> None:
        """The compiled loop wrote ``len(times)`` rows at ``next_row``, of these times (s)."""
        i, n = self.pending, len(times)
        self.times[i:i + n] = times
        self.pending = i + n
        if self.pending == self.BLOCK_ROWS:
            self.flush()

    def flush(self) -> None:
        """Hand the kept rows to the recorder (RecordingError if it fails)."""
        n, self.pending = self.pending, 0
        if n == 0:
            return
        rows = self.block[:n].copy() if self.index is None else self.block[:n, self.index]
        try:
            self.hand(self.times[:n].copy(), rows)
        except OSError as exc:
            raise RecordingError(getattr(exc, "time", float(self.times[n - 1])), exc) from exc
