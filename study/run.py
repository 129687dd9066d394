"""The paper's study end to end: six co-simulations, Table 4, bounds, chattering, figures, report.

    python -m study --ssp build/SpaceRobot.ssp --out results [--stop 30] [--step 1e-3]
                          [--jobs N] [--window 10] [--deviation D1 ... D9] [--no-figures]

Runs the six cases (spacerobot.variants.PAPER_VARIANTS) through the co-simulation master, each in its own
process (one tqdm bar per run, ``study.runs``), each writing its CSV and handing its columns
back (the same doubles: the analysis does not parse the CSVs again, ``--analyse-only`` does),
then writes, under ``--out``:

- ``<case>.csv`` (+ ``<case>.json`` status sidecar): time, q, qd, q_des, u, s, end effector;
- ``itae.csv`` (case,x,...,th3) and ``itae.md`` (ours against Table 4, ratios, FSMC < SMC);
- ``steady_state.md`` (max |u| over the last ``--window`` s against the paper's bounds);
- ``chattering.md`` (total variation per second, share of power above 10 Hz, SMC vs FSMC);
- ``fig3c_fuzzy_map.png``, ``fig6_desired.png``, ... ``fig11_fsmc_vs_smc.png``;
- ``motion-nominal.gif``, ``motion-disturbance.gif`` (FSMC beside SMC) and
  ``viewer-<condition>.html`` (interactive 3D, self-contained), by ``viewer.report``;
- ``report.md``, which embeds all of the above and says where we agree with the paper.

``--no-figures`` leaves out the figures, GIFs and pages (the report says so); a later
``--analyse-only`` on the same folder draws them from the CSVs.

The pipeline: runs (``study.runs``) -> per-case numbers (``study.analysis``) -> facts
(``study.facts``) -> tables (``study.tables``) and the report (``study.report``, a Jinja2
template). Every file is written to a temporary name and renamed, so a reader never sees half a
file.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from cosim import check_run_arguments
from cosim.recorder import atomic_write_text, read_csv
from spacerobot.variants import PAPER_VARIANTS, closed_loop

from . import paper, report, tables
from .analysis import analyse, signals_from_columns
from .runs import run_all
from .facts import study_facts


def write_outputs(out: Path, statuses: dict | None, wall_runs: float, args, tic: float) -> dict:
    """Analyse the runs and write the tables, the figures and report.md; return the facts.
    ``statuses`` = ``{case: status}`` of the runs, with their recorded ``"columns"``; None when
    they were not repeated: then the CSVs in ``out`` are read."""
    if statuses is None:
        runs = {case: read_csv(out / f"{case}.csv") for case in PAPER_VARIANTS}
    else:
        runs = {case: statuses[case].pop("columns") for case in PAPER_VARIANTS}
    res = analyse({case: signals_from_columns(data) for case, data in runs.items()},
                  args.window)
    loops = {case: closed_loop(case, res["deviation"][case]) for case in PAPER_VARIANTS}
    walls = None if statuses is None else {c: s["wall"] for c, s in statuses.items()}
    facts = study_facts(res, loops, {"ssp": str(args.ssp), "out": str(args.out),
                                         "jobs": args.jobs, "wall_runs": wall_runs,
                                         "walls": walls, "cores": os.cpu_count()})
    atomic_write_text(out / "itae.csv", tables.itae_csv(res))
    atomic_write_text(out / "itae.md", tables.itae_markdown(res, facts))
    atomic_write_text(out / "steady_state.md", tables.steady_markdown(res, facts))
    atomic_write_text(out / "chattering.md", tables.chattering_markdown(res, facts))
    sections = {"itae": tables.itae_markdown(res, facts, 3),
                "steady": tables.steady_markdown(res, facts, 3),
                "chattering": tables.chattering_markdown(res, facts, 3)}
    paths, motion = {}, []
    if args.no_figures:  # no pictures of an earlier run beside this run's report
        for stale in [*out.glob("fig*.png"), *out.glob("motion-*.gif"), *out.glob("viewer-*.html")]:
            stale.unlink()
    else:
        tr = facts["setup"]["trajectory"]
        paths, motion = draw(out, runs, args.jobs, facts["horizon"]["window"],
                             (tr["t0"], tr["tf"]))
    facts["run"]["wall_total"] = time.perf_counter() - tic
    atomic_write_text(out / "report.md", report.render(facts, sections,
                                                       {k: p.name for k, p in paths.items()},
                                                       motion))
    return facts


def draw(out: Path, runs: dict, jobs: int, window: float = 10.0,
         trajectory: tuple[float, float] = (0.0, 20.0)) -> tuple[dict, list[str]]:
    """The figures, GIFs and 3D pages of the runs, on one pool of ``jobs`` forked processes:
    the GIFs (the longest jobs) first, then the figures, the slowest first, while this process
    builds the pages. ``window`` and ``trajectory``: ``figures.register``. Returns
    ``({key: figure path}, report section of the motion)``."""
    # imported here: matplotlib and the viewer are half of the start-up of a --no-figures run
    from viewer.report import Motion, forked_pool

    from . import figures
    names = figures.register(runs, out, window, trajectory)  # before the pool forks: its workers inherit them
    motion = Motion(out, runs, {c: (f"fsmc-{c}", f"smc-{c}") for c in paper.CONDITIONS},
                    gifs=("nominal", "disturbance"))
    with forked_pool(jobs) as pool:
        motion.submit(pool)
        drawn = figures.submit(pool, names)
        section = motion.finish()
        return {n: p if pool is None else p.result() for n, p in drawn.items()}, section


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=Path("build/SpaceRobot.ssp"))
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--stop", type=float, default=30.0, help="horizon [s] (default 30)")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="parallel processes (default: number of cores)")
    parser.add_argument("--window", type=float, default=10.0,
                        help="steady-state window: the last WINDOW s (default 10)")
    parser.add_argument("--deviation", type=float, nargs=9, metavar="D",
                        help="initial deviation q(0) - q_des(0), paper order x y z phi theta "
                             "psi th1 th2 th3 [m, rad] (default: the fitted one of the SSP)")
    parser.add_argument("--no-progress", action="store_true", help="no tqdm bars")
    parser.add_argument("--no-figures", action="store_true",
                        help="the runs, tables and report only: no figures, GIFs or 3D pages "
                             "(about half the time; --analyse-only draws them later)")
    parser.add_argument("--analyse-only", action="store_true",
                        help="skip the runs, re-analyse the CSVs already in --out")
    args = parser.parse_args(argv)
    try:
        check_run_arguments(0.0, args.stop, args.step)
        if args.jobs < 1:
            raise ValueError(f"--jobs {args.jobs}: must be >= 1")
        if not args.window > 0:
            raise ValueError(f"--window {args.window}: must be > 0 s")
        if not args.analyse_only and not args.ssp.is_file():
            raise ValueError(f"--ssp {args.ssp}: no such file (run `make build` first)")
        if args.analyse_only:
            missing = [c for c in PAPER_VARIANTS if not (args.out / f"{c}.csv").is_file()]
            if missing:
                raise ValueError(f"--analyse-only: no {args.out / (missing[0] + '.csv')} "
                                 "(run the study first)")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    tic = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    statuses = None
    if not args.analyse_only:
        statuses = run_all(args.ssp, args.out, args.stop, args.step, args.jobs,
                           bar=not args.no_progress, deviation=args.deviation, keep=True)
        failed = [c for c, s in statuses.items() if not s.get("complete")]
        if failed:
            print(f"error: runs did not complete: {', '.join(failed)}", file=sys.stderr)
            return 1
    wall_runs = time.perf_counter() - tic
    facts = write_outputs(args.out, statuses, wall_runs, args, tic)
    hz = facts["horizon"]
    wall = time.perf_counter() - tic
    print(f"\nstudy: {len(PAPER_VARIANTS)} cases x {hz['stop']:g} s at h = {hz['step']:g} s, "
          f"{args.jobs} workers: runs {wall_runs:.1f} s, total wall time {wall:.1f} s "
          f"-> {args.out}/report.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
