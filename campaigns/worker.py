"""One run of a campaign, and the worker process that runs them.

``run_one`` is one co-simulation with a run's parameter values applied; it returns the run's
row (status, error, wall time, metric columns) and never raises for a failing model.

Runs execute in worker processes (``python -m campaigns.worker FD``), one run at a time each,
so that nothing a model does can take the campaign down: a ``Supervisor`` (in the driver's
local pool, or in a Dask worker) sends a run over a socket, waits at most the campaign's
timeout, and kills the process if the run takes longer (a hung doStep) — or notices that it died
(a crash, a kill) — and records that run as failed; the next run gets a fresh process. A worker
keeps the parsed system between runs; it dies with its supervisor (PR_SET_PDEATHSIG on Linux)
and its temporary files (its own TMPDIR) are removed when it ends, or, if the supervisor was
killed too, by the next supervisor that starts.
"""
from __future__ import annotations

import atexit
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path

from .metrics import compute_metrics, record

_SYSTEMS: dict = {}


def _system(ssp: str, variant: str | None):
    """The parsed base system, cached per worker process."""
    from cosim.ssd import read_system_description
    key = (str(ssp), variant)
    if key not in _SYSTEMS:
        _SYSTEMS[key] = read_system_description(ssp, variant)
    return _SYSTEMS[key]


def run_one(ssp: str, variant: str | None, params: dict, stop: float, step: float, metrics,
            keep_data: bool = False) -> dict:
    """One co-simulation of ``ssp`` (``variant``) with ``params`` applied, 0 to ``stop`` s at
    ``step`` s; returns ``status`` ("ok"/"failed"), ``error``, ``wall`` (s), the metric
    columns (absent if it failed; a non-finite metric marks the run failed) and what the FMUs
    logged: ``warnings`` (fmi2Warning messages, repeats included) and ``fmu_log`` (the first
    text of each distinct warning or error, one a line; the worker prints none, the campaign
    reports them grouped, ``analysis.logged``). With ``keep_data`` the recorded arrays come
    back under ``data``."""
    from cosim import CoSimulation
    from cosim.recorder import MemoryRecorder
    from cosim.ssd import with_parameters
    tic = time.perf_counter()
    sim = None
    try:
        sim = CoSimulation(with_parameters(_system(ssp, variant), params),
                           record=record(metrics), log={"console": False})
        data = sim.run(stop=stop, step=step, start=0.0, recorder=MemoryRecorder()).result()
        values = compute_metrics(data, metrics)
        bad = [f"{k} = {v!r}" for k, v in values.items() if not math.isfinite(v)]
        row = {"status": "failed" if bad else "ok",
               "error": f"NonFinite: {', '.join(bad[:3])} (the run's outputs are not finite)"
                        if bad else "", **values}
        if keep_data:
            row["data"] = data
    except Exception as exc:  # noqa: BLE001 - a failed run is a result, not a crash
        row = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"[:4000]}
    row["wall"] = time.perf_counter() - tic
    logged = sim.fmu_log.status() if sim is not None and sim.fmu_log is not None else None
    row["warnings"] = logged["warnings"] if logged else 0
    row["fmu_log"] = "\n".join(f"{e['component']}: {e['status']}: {e['message']}"
                                for e in logged["log"])[:4000] if logged else ""
    return row


# -- the worker process -------------------------------------------------------------------
def _die_with_parent() -> None:
    """Linux: get SIGKILL when the process (thread) that started us ends."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux: rely on EOF
        pass


def main(argv: list[str] | None = None) -> int:
    """Serve runs over the socket ``argv[0]`` (a file descriptor) until it closes."""
    argv = sys.argv[1:] if argv is None else argv
    parent = os.getppid()
    _die_with_parent()
    if os.getppid() != parent:  # pragma: no cover - the supervisor died while we started
        return 1
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the supervisor's to handle
    conn = Connection(int(argv[0]))
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):
            return 0
        conn.send(run_one(**request))


def _failed(error: str, tic: float) -> dict:
    return {"status": "failed", "error": error, "wall": time.perf_counter() - tic}


def _ended(code: int) -> str:
    if code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with status {code}"


def _stderr_fd() -> int | None:
    """Our stderr, for the worker's stdout: whatever a model prints stays off our stdout."""
    try:
        return sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        return None


SCRATCH = "campaign-worker-"  # + supervisor pid: a worker's TMPDIR
_swept = False


def _sweep() -> None:
    """Remove the worker folders left by supervisors that were killed (once per process)."""
    global _swept
    if _swept:
        return
    _swept = True
    for folder in Path(tempfile.gettempdir()).glob(f"{SCRATCH}*-*"):
        try:
            os.kill(int(folder.name[len(SCRATCH):].split("-")[0]), 0)
        except ProcessLookupError:
            shutil.rmtree(folder, ignore_errors=True)
        except (ValueError, OSError):  # not ours, or a live process of another user
            pass


# Why our own supervisor and not a maintained pool (pebble 5.2.3's ProcessPool, measured
# 2026-12 on this 2-core machine): pebble does the local pool's job as well -- a timeout kills
# the worker, a killed worker is a ProcessExpired with its exit code, and 12 runs (0.5 s, 2
# jobs) gave bit-identical rows at the same throughput within the shared machine's noise (ours
# 8.0-11.7 s, pebble 11.0-13.3 s). It cannot do two things this module needs:
# * run inside a Dask worker: Dask's worker processes are daemonic by default
#   (distributed.worker.daemon = True) and multiprocessing refuses them children
#   ("AssertionError: daemonic processes are not allowed to have children"); a Supervisor
#   starts ``python -m campaigns.worker`` with subprocess, which works there, so both backends
#   run the same worker and their rows are bit-identical;
# * start workers safely from a threaded driver without a ``__main__`` guard in the user's
#   script: fork is unsafe with threads, and with spawn an unguarded script that calls
#   campaigns.run breaks the pool ("BrokenProcessPool: All workers expired").
# Also, a killed worker's scratch folder is ours to remove at once; pebble has no hook for it.
class Supervisor:
    """Runs requests (``run_one`` keyword arguments) in one worker process, one at a time.

    ``run(request, timeout)`` always returns a row: the worker's, or a failed one if the run
    exceeded ``timeout`` s of wall time (the worker is killed) or the worker died during it.
    ``kill()`` may be called from another thread to stop at once; ``close()`` when done."""

    def __init__(self):
        self.proc: subprocess.Popen | None = None
        self.conn: Connection | None = None
        self.scratch: str | None = None
        self.stopping = False
        self._lock = threading.Lock()

    def _start(self) -> None:
        _sweep()
        ours, theirs = socket.socketpair()
        self.scratch = tempfile.mkdtemp(prefix=f"{SCRATCH}{os.getpid()}-")
        root = str(Path(__file__).resolve().parent.parent)
        env = {**os.environ, "TMPDIR": self.scratch,
               "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
        with theirs:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "campaigns.worker", str(theirs.fileno())],
                pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL, stdout=_stderr_fd(),
                env=env)
        self.conn = Connection(ours.detach())

    def _stop(self) -> None:
        """Kill the worker (if alive) and remove its files."""
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            self.proc = None
        if self.conn is not None:
            self.conn.close()
            self.conn = None
        if self.scratch is not None:
            shutil.rmtree(self.scratch, ignore_errors=True)
            self.scratch = None

    def run(self, request: dict, timeout: float) -> dict:
        tic = time.perf_counter()
        with self._lock:
            if self.stopping:
                return _failed("Cancelled: the campaign is stopping", tic)
            if self.proc is not None and self.proc.poll() is not None:
                self._stop()  # died while idle: not this run's fault
            if self.proc is None:
                self._start()
            proc, conn = self.proc, self.conn
        try:
            conn.send(request)
            ready = conn.poll(timeout)
        except OSError:
            ready = True  # the worker is gone; recv below says how
        if not ready:
            with self._lock:
                self._stop()
            return _failed(f"RunTimeout: no result after {timeout:g} s of wall time "
                           "(campaign.timeout); the worker process was killed", tic)
        try:
            return conn.recv()
        except (EOFError, OSError):
            code = proc.wait()
            with self._lock:
                self._stop()
            return _failed(f"WorkerDied: the worker process {_ended(code)} during the run", tic)

    def kill(self) -> None:
        """Stop now (from any thread): kill the worker; later ``run`` calls return at once."""
        self.stopping = True
        proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.kill()

    def close(self) -> None:
        with self._lock:
            self._stop()


_LOCAL = threading.local()


def supervised(request: dict, timeout: float) -> dict:
    """``run_one(**request)`` in this thread's worker process (started on first use)."""
    if getattr(_LOCAL, "supervisor", None) is None:
        _LOCAL.supervisor = Supervisor()
        atexit.register(_LOCAL.supervisor.close)
    return _LOCAL.supervisor.run(request, timeout)


if __name__ == "__main__":
    sys.exit(main())
