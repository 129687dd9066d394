"""Running a campaign: which runs are missing, where they execute, storing each as it ends.

Two backends run the same worker processes (``campaigns.worker``), so their rows are
bit-identical: the local pool (``jobs`` threads in this process, each supervising one worker
process) and a Dask distributed cluster (each run one task; on the Dask worker a supervisor
runs it in a worker process of its own). Either way a run that hangs past the campaign's
timeout, crashes its process or loses its worker is stored as a failed row and the campaign
goes on.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import queue
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from cosim.recorder import atomic_write_text

from .errors import CampaignError, RunError
from .sampling import overrides
from .storage import FolderLock, finished_rows, prepare, read_rows, write_row
from .worker import Supervisor, supervised

log = logging.getLogger("campaigns")


def request(campaign, params: dict) -> dict:
    """The keyword arguments of ``worker.run_one`` for one run with ``params``."""
    return {"ssp": str(campaign.ssp), "variant": campaign.variant, "params": params,
            "stop": campaign.stop, "step": campaign.step, "metrics": campaign.metrics}


def missing_runs(campaign, samples, done) -> list[tuple[int, str, dict, dict]]:
    """``(sample, design, drawn numbers, parameter values)`` of every run not in ``done``."""
    tasks = []
    for drawn in samples.to_dict("records"):
        sample = int(drawn.pop("sample"))
        for design in campaign.designs:
            if (sample, design) not in done:
                tasks.append((sample, design, drawn, overrides(campaign, drawn, design)))
    return tasks


def run_local(campaign, tasks, jobs: int, timeout: float, complete) -> None:
    """Each task in one of ``jobs`` worker processes; ``complete(task, row)`` as each ends."""
    supervisors = [Supervisor() for _ in range(min(jobs, len(tasks)))]
    free: queue.SimpleQueue = queue.SimpleQueue()
    for s in supervisors:
        free.put(s)

    def work(task):
        supervisor = free.get()
        try:
            return supervisor.run(request(campaign, task[3]), timeout)
        finally:
            free.put(supervisor)

    pool = ThreadPoolExecutor(max_workers=len(supervisors), thread_name_prefix="campaign")
    futures = {pool.submit(work, t): t for t in tasks}
    try:
        for fut in as_completed(futures):
            complete(futures[fut], fut.result())
    finally:  # also on Ctrl-C: kill the workers, so that no thread waits for a run
        for fut in futures:
            fut.cancel()
        for s in supervisors:
            s.kill()
        pool.shutdown(wait=True)
        for s in supervisors:
            s.close()


_SSP_FILES: dict[str, Path] = {}


def dask_run(ssp: bytes, req: dict, timeout: float) -> dict:
    """A Dask task: the run ``req`` in a worker process of this Dask worker. ``ssp`` is the
    archive's bytes (workers need not share our file system), written once per worker."""
    digest = hashlib.sha256(ssp).hexdigest()
    if digest not in _SSP_FILES:
        path = Path(tempfile.gettempdir()) / f"cosim-campaign-{digest[:16]}.ssp"
        if not path.exists():
            tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
            tmp.write_bytes(ssp)
            os.replace(tmp, path)
        _SSP_FILES[digest] = path
    return supervised({**req, "ssp": str(_SSP_FILES[digest])}, timeout)


def connect(client_class, address: str, connect_timeout: float, scheduler: str | None = None):
    """A Dask client of the scheduler at ``address``, or RunError within ``connect_timeout``
    seconds (plus 2 s of grace). The client's own timeout does not bound a server that accepts
    the connection and never speaks Dask's protocol (an HTTP server): the handshake runs in a
    daemon thread and is abandoned at the deadline."""
    import threading

    result: dict = {}

    def attempt():
        try:
            result["client"] = client_class(address, timeout=connect_timeout)
        except Exception as exc:  # noqa: BLE001 - any failure to connect is one message
            result["error"] = exc

    thread = threading.Thread(target=attempt, name="dask-connect", daemon=True)
    thread.start()
    thread.join(connect_timeout + 2.0)
    where = scheduler or address
    if thread.is_alive():
        raise RunError(f"cannot reach the Dask scheduler {where!r} within {connect_timeout:g} s: "
                       "it accepts connections but does not answer as a Dask scheduler")
    if "error" in result:
        exc = result["error"]
        raise RunError(f"cannot reach the Dask scheduler {where!r} within {connect_timeout:g} s: "
                       f"{type(exc).__name__}: {exc}")
    return result["client"]


def run_dask(campaign, tasks, scheduler: str, jobs: int, timeout: float, complete,
             connect_timeout: float = 10.0) -> None:
    """Each task on the Dask cluster at ``scheduler`` (``"local"``: a LocalCluster of ``jobs``
    single-threaded worker processes started here)."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed as dask_completed
    except ImportError:
        raise RunError("--scheduler needs dask.distributed: pip install '.[cluster]'") from None
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
        address = cluster.scheduler_address if cluster else scheduler
        client = connect(Client, address, connect_timeout, scheduler)
        try:
            ssp = client.scatter(campaign.ssp.read_bytes(), broadcast=True)
            futures = {client.submit(dask_run, ssp, request(campaign, t[3]), timeout,
                                     pure=False, retries=1): t for t in tasks}
            try:
                for fut in dask_completed(futures):
                    try:
                        row = fut.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: that run failed
                        row = {"status": "failed", "wall": math.nan,
                               "error": f"{type(exc).__name__}: {exc}"[:4000]}
                    complete(futures[fut], row)
            except BaseException:
                client.cancel(list(futures))
                raise
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def check_jobs(jobs) -> int:
    """``jobs`` (None: all cores) as a number of worker processes >= 1, or CampaignError."""
    if jobs is None:
        return os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise CampaignError([f"--jobs {jobs!r}: must be an integer >= 1 (worker processes)"])
    return jobs


def run(campaign, out: Path | str, scheduler: str | None = None, jobs: int | None = None,
        progress: bool = True, retry_failed: bool = False, analyse_results: bool = True,
        if_changed: str = "refuse", timeout: float | None = None,
        connect_timeout: float = 10.0) -> dict:
    """Run (or resume) a campaign into ``out``; returns counts and throughput.

    One runner per folder at a time. ``timeout`` (s of wall time per run) overrides
    ``campaign.timeout``; ``if_changed`` see ``storage.prepare``. Raises RunError if the
    scheduler cannot be reached, or after writing the outputs if every run failed."""
    jobs = check_jobs(jobs)
    timeout = campaign.timeout if timeout is None else timeout
    if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
        raise CampaignError([f"--timeout {timeout!r}: must be a number of seconds > 0"])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with FolderLock(out):
        return _run_locked(campaign, out, scheduler, jobs, progress, retry_failed,
                           analyse_results, if_changed, timeout, connect_timeout)


def _run_locked(campaign, out, scheduler, jobs, progress, retry_failed, analyse_results,
                if_changed, timeout, connect_timeout):
    from tqdm import tqdm

    from .analysis import analyse
    samples = prepare(campaign, out, if_changed)
    done = finished_rows(out, campaign)
    if retry_failed and done:
        table = read_rows(out, campaign)
        for r in table[table["status"] != "ok"].itertuples():
            done.pop((int(r.sample), r.design)).unlink()
    tasks = missing_runs(campaign, samples, done)
    designs = len(campaign.designs)
    total = len(samples) * designs
    where = f"Dask scheduler {scheduler}" if scheduler else f"local pool of {jobs}"
    log.info(f"campaign {campaign.name}: {len(samples)} samples x {designs} designs = {total} runs, "
             f"{total - len(tasks)} already done, {len(tasks)} to run on {where} "
             f"(timeout {timeout:g} s per run)")
    tic = time.perf_counter()
    with tqdm(total=total, initial=total - len(tasks), unit="run", disable=not progress,
              dynamic_ncols=True, desc=campaign.name) as bar:
        def complete(task, row):
            sample, design, drawn, _ = task
            write_row(out, {"sample": sample, "design": design, **drawn, **row})
            bar.update(1)
        if tasks and scheduler:
            run_dask(campaign, tasks, scheduler, jobs, timeout, complete, connect_timeout)
        elif tasks:
            run_local(campaign, tasks, jobs, timeout, complete)
    wall = time.perf_counter() - tic
    stats = {"runs": total, "computed": len(tasks), "wall": wall,
             "runs_per_s": len(tasks) / wall if tasks else float("nan"),
             "samples_per_s": len(tasks) / designs / wall if tasks else float("nan")}
    if tasks:
        log.info(f"computed {len(tasks)} runs in {wall:.1f} s: {stats['runs_per_s']:.3f} runs/s "
                 f"({stats['samples_per_s']:.3f} samples/s, each sample = {designs} designs)")
    atomic_write_text(out / "throughput.json",
                      json.dumps({**stats, "where": where}, indent=2) + "\n")
    if analyse_results:
        result = analyse(campaign, out)
        stats["failed"] = result["failed"]
        if result["rows"] and not result["ok"]:
            raise RunError(f"all {result['rows']} runs failed (see the list above and "
                           f"{out / 'worst.csv'})")
    return stats
