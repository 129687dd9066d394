"""Robustness campaigns: many co-simulations of one SSP with sampled parameter values.

    python -m campaigns check   CAMPAIGN.toml
    python -m campaigns samples CAMPAIGN.toml
    python -m campaigns run     CAMPAIGN.toml --out results/campaign [--jobs N] [--timeout S]
                                [--scheduler tcp://host:8786 | --scheduler local]
    python -m campaigns rerun   CAMPAIGN.toml 7 [--design SMC] [--print] [--csv f.csv]
    python -m campaigns analyse CAMPAIGN.toml --out results/campaign

Format, backends and outputs: docs/campaigns.md. Exit status 0 on success, 2 on a bad campaign
file or argument (one line per problem), 1 when the campaign cannot run or every run failed.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import numpy as np

from .errors import CampaignError, RunError


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2 (argparse prints the whole usage)
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def _positive(kind):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not value > 0 or value != value or value == float("inf"):
            raise argparse.ArgumentTypeError(f"{text} must be > 0"
                                             + (" (an integer)" if kind is int else ""))
        return value
    return parse


def rerun(campaign, sample: int, designs, csv: Path | None = None) -> dict:
    """Run one sample again (every design given, in this process) and return ``{design: metrics}``;
    with ``csv`` also record the signals' columns (``csv`` gets ``-<design>`` if several)."""
    from cosim.recorder import CsvRecorder

    from .sampling import sample_overrides
    from .worker import run_one
    results = {}
    for design in designs:
        params = sample_overrides(campaign, sample, design)
        row = run_one(str(campaign.ssp), campaign.variant, params, campaign.stop, campaign.step,
                      campaign.metrics, keep_data=csv is not None)
        data = row.pop("data", None)
        if csv and data is not None:
            path = Path(csv)
            path = path.with_name(f"{path.stem}-{design}{path.suffix}") if len(designs) > 1 else path
            rec = CsvRecorder(path)
            cols = [k for k in data if k != "time"]
            rec.open(cols, [""] * len(cols))
            for i, t in enumerate(data["time"]):
                rec.record(t, np.array([data[k][i] for k in cols]))
            rec.close({"complete": True, "sample": sample, "design": design})
        results[design] = row
    return results


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m campaigns", description=__doc__,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in ("check", "samples", "run", "rerun", "analyse"):
        s = sub.add_parser(name)
        s.add_argument("campaign", type=Path, help="campaign TOML file")
        s.add_argument("--ssp", type=Path, help="override campaign.ssp")
        if name in ("run", "analyse"):
            s.add_argument("--out", type=Path, default=Path("results/campaign"))
        if name == "run":
            s.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port), or "
                                               "'local' for a LocalCluster of --jobs workers")
            s.add_argument("--jobs", type=_positive(int),
                           help="worker processes (default: all cores)")
            s.add_argument("--timeout", type=_positive(float),
                           help="s of wall time per run (default: campaign.timeout)")
            s.add_argument("--connect-timeout", type=_positive(float), default=10.0,
                           help="s to wait for the Dask scheduler (default 10)")
            s.add_argument("--retry-failed", action="store_true",
                           help="recompute the stored runs whose status is not ok")
            s.add_argument("--no-progress", action="store_true")
            s.add_argument("--if-changed", choices=("refuse", "restart"), default="refuse",
                           help="when --out holds rows of another campaign or .ssp: refuse "
                                "(default) or discard them and start over")
        if name == "rerun":
            s.add_argument("sample", type=int)
            s.add_argument("--design", "--arm", "--mode", action="append", dest="design",
                           help="design(s) to rerun (default: all the campaign's designs)")
            s.add_argument("--print", action="store_true", dest="only_print",
                           help="only print the exact parameter dict")
            s.add_argument("--csv", type=Path, help="also record the signals to this CSV")
    return p


def main(argv: list[str] | None = None) -> int:
    from .analysis import analyse
    from .runner import run
    from .sampling import draw_samples, sample_overrides
    from .definition import load
    args = parser().parse_args(argv)
    log = logging.getLogger("campaigns")
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False
    try:
        campaign = load(args.campaign, args.ssp)
        if args.command == "check":
            print(f"{campaign.path}: ok, {campaign.n_samples} samples x {len(campaign.designs)} "
                  f"designs ({', '.join(campaign.designs)}), T = {campaign.stop:g} s, "
                  f"h = {campaign.step:g} s, {len(campaign.metric_columns())} metric columns")
        elif args.command == "samples":
            print(draw_samples(campaign).to_csv(index=False), end="")
        elif args.command == "run":
            run(campaign, args.out, args.scheduler, args.jobs, not args.no_progress,
                args.retry_failed, if_changed=args.if_changed, timeout=args.timeout,
                connect_timeout=args.connect_timeout)
        elif args.command == "analyse":
            print(json.dumps(analyse(campaign, args.out), indent=2))
        else:
            designs = args.design or list(campaign.designs)
            if args.only_print:
                print(json.dumps({a: sample_overrides(campaign, args.sample, a) for a in designs},
                                 indent=2))
            else:
                print(json.dumps(rerun(campaign, args.sample, designs, args.csv), indent=2))
    except CampaignError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except RunError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # --out on a file, a read-only folder, a full disk
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("error: interrupted; the finished runs are stored, run again to resume",
              file=sys.stderr)
        return 130
    return 0
