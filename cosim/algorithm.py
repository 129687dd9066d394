"""Master algorithms: which FMI calls one communication step makes, in which order, at which times.

libcosim separates the *algorithm* (the stepping scheme, which owns the simulators it steps),
the *observers* (what is recorded) and the *execution* (which ties them and runs the loop); so
does this package: an ``Algorithm`` here, a recorder in ``cosim.recorder``, the execution in
``cosim.execution.CoSimulation``, which calls the algorithm and nothing calls back. An
algorithm is given its simulators with ``attach`` and decides:

``order(system, fmus)``
    the FMUs' order (fmi2DoStep is called in it);
``initialize(start, stop, parameters)``
    instantiate, set up, apply the parameter sets, leave Initialization Mode; afterwards
    ``calls`` and ``steppers`` hold the prepared calls of one communication step;
``exchange_calls()``
    the flat list of prepared calls that read outputs and set inputs at a communication
    point (``exchange()`` runs them), run once after initialization and once after every FMU
    has stepped;
``clock(start, step)``
    the communication points t_n and the step size passed to fmi2DoStep.

Two algorithms are provided, chosen by name (``ALGORITHMS``):

``gauss-seidel`` (the default)
    Outputs at t_n in feedthrough order (a topological order of "an input depends on that
    FMU's output through direct feedthrough"): each FMU gets its feedthrough inputs from the
    outputs already read at t_n, then its outputs are read; then every input no output depends
    on (a plant's actuation) is set. A controller thus sees the plant state and the reference
    of the same instant: no hidden one-step delay. A cycle of feedthrough dependencies is an
    algebraic loop and is refused before anything runs. Time: t_n = t0 + n h (never
    accumulated), every step h.
``jacobi``
    libcosim's ``fixed_step_algorithm`` (src/cosim/algorithm/fixed_step_algorithm.cpp, commit
    52cc825 of open-simulation-platform/libcosim): every FMU steps, then every output is read,
    then every connected input is set. An FMU therefore integrates over [t_n, t_n+1] the
    inputs read after the step *to* t_n, which its sources computed from their own inputs of
    t_n-1: every connection through a feedthrough FMU is delayed by one step (an O(h)
    perturbation), which also breaks algebraic loops, so they are accepted. Initialization as
    libcosim's ``initialize``: (number of FMUs) rounds of "read every output, set every
    input" in Initialization Mode, then fmi2ExitInitializationMode for all. Time as libcosim:
    integer nanoseconds, t_n = (t0_ns + n h_ns) / 1e9 s and the step passed to fmi2DoStep is
    t_n+1 - t_n in double (``to_double_duration``, include/cosim/time.hpp); t0 and h must be
    whole nanoseconds. With the same FMUs and SSP this reproduces libcosim bit for bit
    (tests/test_libcosim.py).
"""
from __future__ import annotations

import copy
import graphlib

from .fmu import FmuInstance
from .ssd import SystemDescription, SystemDescriptionError
from .transfer import Transfers

NS = 1_000_000_000  # libcosim's time unit: 1 ns


def feedthrough_inputs(fmu: FmuInstance) -> set[str]:
    """Names of the inputs some output depends on (all inputs if dependencies are not given)."""
    inputs = {v.name for v in fmu.model.modelVariables if v.causality == "input"}
    needed: set[str] = set()
    for unknown in fmu.model.outputs:
        deps = unknown.dependencies
        needed |= inputs if deps is None else {d.name for d in deps if d.name in inputs}
    return needed


def evaluation_order(system: SystemDescription, fmus: dict[str, FmuInstance]) -> list[str]:
    """FMU names so that every feedthrough input's source comes first; raise on a loop."""
    graph: dict[str, set[str]] = {name: set() for name in system.components}
    for name, fmu in fmus.items():
        through = feedthrough_inputs(fmu)
        for c in system.connections:
            if c.end_element == name and c.end_connector in through:
                graph[name].add(c.start_element)
    try:
        return list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as exc:
        cycle = " -> ".join(exc.args[1])
        raise SystemDescriptionError(
            [f"algebraic loop: direct feedthrough around {cycle} (the gauss-seidel algorithm "
             "cannot order it; the jacobi algorithm delays every connection by one step)"]) \
            from None


class FixedClock:
    """t_n = start + n h (never accumulated), every step exactly h (s)."""

    def __init__(self, start: float, step: float):
        self.start, self.step = start, step

    def time(self, n: int) -> float:
        """The n-th communication point (s)."""
        return self.start + n * self.step

    def step_size(self, n: int) -> float:
        """The step (s) passed to fmi2DoStep from t_n."""
        return self.step


class NanosecondClock:
    """libcosim's time: t_n = (start_ns + n h_ns) / 1e9 s, step t_n+1 - t_n in double."""

    def __init__(self, start: float, step: float):
        self.start_ns, self.step_ns = whole_ns(start, "start"), whole_ns(step, "step")
        if self.step_ns <= 0:
            raise ValueError(f"step = {step!r} s: must be at least 1 ns")

    def time(self, n: int) -> float:
        """The n-th communication point (s), rounded once from integer nanoseconds."""
        return (self.start_ns + n * self.step_ns) / NS

    def step_size(self, n: int) -> float:
        """t_n+1 - t_n (s), as libcosim's ``to_double_duration``."""
        return self.time(n + 1) - self.time(n)


def whole_ns(seconds: float, what: str) -> int:
    """``seconds`` as whole nanoseconds; ValueError if it is not one. Allowed: the rounding of
    ``seconds * 1e9`` in double (1e-12 of the count, some 5000 ulps: 0.1 + 0.2 s passes) or
    1e-6 ns, whichever is larger; 0.1000000004 s (0.4 ns off) is refused, where a tolerance
    relative to the count alone would let it through and drop 0.4 ns every step."""
    ns = round(seconds * NS)
    if abs(ns - seconds * NS) > max(1e-6, 1e-12 * abs(ns)):
        raise ValueError(f"{what} = {seconds!r} s is not a whole number of nanoseconds, the "
                         "time unit of the jacobi algorithm (as libcosim)")
    return ns


class Algorithm:
    """The interface (and what both algorithms share). Subclass and override ``order``,
    ``exchange_calls``, ``clock`` and, if needed, ``settle``. One instance steps one system:
    ``algorithm_named`` gives each co-simulation its own."""

    name = "algorithm"
    fmus: dict[str, FmuInstance]
    sequence: list[str]
    transfers: Transfers
    #: prepared (FMU, kind, call) triples of the exchange, and (FMU, step(t, h)) per FMU in
    #: ``sequence``: what one communication step calls (set by ``initialize``)
    calls: list[tuple]
    steppers: list[tuple]

    def order(self, system: SystemDescription, fmus: dict[str, FmuInstance]) -> list[str]:
        """The FMUs' order; raise SystemDescriptionError if the system cannot be run."""
        return list(system.components)

    def attach(self, fmus: dict[str, FmuInstance], sequence: list[str],
               transfers: Transfers) -> None:
        """Take the simulators to step, in ``sequence`` (from ``order``), and the transfers
        between them."""
        self.fmus, self.sequence, self.transfers = fmus, sequence, transfers

    def initialize(self, start: float, stop: float, parameters: dict[str, dict]) -> None:
        """Instantiate every FMU, fmi2SetupExperiment + fmi2EnterInitializationMode, apply
        ``parameters[name]`` (the component's parameter set), prepare ``calls`` and
        ``steppers``, ``settle``, then fmi2ExitInitializationMode for all (each step in
        ``sequence``)."""
        for name in self.sequence:
            fmu = self.fmus[name]
            fmu.instantiate()
            fmu.setup(start, stop)
            fmu.set_start_values(parameters[name])
        self.calls = self.exchange_calls()
        self.steppers = [(name, self.fmus[name].stepper()) for name in self.sequence]
        self.settle()
        for name in self.sequence:
            self.fmus[name].call("fmi2ExitInitializationMode")

    def settle(self) -> None:
        """Work in Initialization Mode before leaving it (none by default)."""

    def exchange_calls(self) -> list[tuple]:
        """Prepared (FMU, kind, call) triples that bring the FMUs to a communication point."""
        raise NotImplementedError

    def exchange(self) -> None:
        """Read outputs and set inputs at the current communication point (``calls``)."""
        for _, _, call in self.calls:
            call()

    def clock(self, start: float, step: float):
        """The time base: an object with ``time(n)`` and ``step_size(n)`` (s)."""
        return FixedClock(start, step)


class GaussSeidel(Algorithm):
    """Feedthrough-ordered fixed-step algorithm (see the module docstring)."""

    name = "gauss-seidel"

    def order(self, system, fmus):
        return evaluation_order(system, fmus)

    def exchange_calls(self):
        calls, transfers = [], self.transfers
        through = {name: feedthrough_inputs(self.fmus[name]) for name in self.sequence}
        for name in self.sequence:
            calls += transfers.write_calls(name, through[name].__contains__)
            calls += transfers.read_calls(name)
        for name in self.sequence:
            calls += transfers.write_calls(name,
                                           lambda port, early=through[name]: port not in early)
        return calls


class Jacobi(Algorithm):
    """libcosim's fixed-step Jacobi algorithm (see the module docstring)."""

    name = "jacobi"

    def exchange_calls(self):
        reads = [call for name in self.sequence for call in self.transfers.read_calls(name)]
        return reads + [call for name in self.sequence
                        for call in self.transfers.write_calls(name)]

    def settle(self):
        for _ in range(len(self.fmus)):
            self.exchange()

    def clock(self, start, step):
        return NanosecondClock(start, step)


ALGORITHMS = {cls.name: cls for cls in (GaussSeidel, Jacobi)}


def algorithm_named(name: str | Algorithm) -> Algorithm:
    """A new Algorithm from its name (``ALGORITHMS``), or a fresh copy of the one given (an
    algorithm holds the simulators of the one system it steps); ValueError if unknown."""
    if isinstance(name, Algorithm):
        return copy.copy(name)
    if name not in ALGORITHMS:
        raise ValueError(f"algorithm {name!r}: must be one of {', '.join(ALGORITHMS)}")
    return ALGORITHMS[name]()
