"""A campaign's outputs from its stored rows: results, summary, worst cases, failures, plots.

``analyse(campaign, out)`` writes ``results.parquet``/``.csv`` (all rows), ``summary.csv``
(statistics per metric column and design, and the paired comparisons ``results.compare``),
``worst.csv`` (the worst samples with their exact parameter values, and every failed run),
``answer.csv``/``answer.txt`` (the comparisons the campaign was defined for, ``results.compare``:
per metric column the paired difference A - B with its spread and a verdict computed from the
samples, printed at the end of the campaign) and PNG plots laid out from the metric columns; it
reports failed runs grouped by message.
"""
from __future__ import annotations

import json
import logging
import math
import os
from pathlib import Path

import numpy as np

from cosim.recorder import atomic_write_text

from .errors import CampaignError
from .metrics import FUNCTIONS
from .sampling import draw_samples, overrides
from .storage import read_rows

log = logging.getLogger("campaigns")
PERCENTILES = (5, 25, 50, 75, 95)


def summarize(campaign, table):
    """summary.csv: per metric column and design n, mean, std, min, p5, p25, p50, p75, p95, max
    (of the runs with status ok); per ``compare`` pair (A, B), paired by sample, the ratio of
    means ``A/B_mean`` and the shares of samples where A's value is lower / equal."""
    import pandas as pd
    ok = table[table["status"] == "ok"]
    units = campaign.metric_units()
    rows = []
    for col in campaign.metric_columns():
        row = {"metric": col, "unit": units[col]}
        for design in campaign.designs:
            x = ok.loc[ok["design"] == design, col].to_numpy(float)
            stats = {"n": len(x)}
            if len(x):
                q = np.percentile(x, PERCENTILES)
                stats.update(mean=x.mean(), std=x.std(ddof=1) if len(x) > 1 else 0.0,
                             min=x.min(), **{f"p{p}": v for p, v in zip(PERCENTILES, q)},
                             max=x.max())
            row.update({f"{design}_{k}": v for k, v in stats.items()})
        for a, b in campaign.compare:
            both = ok[ok["design"].isin([a, b])]
            pair = both.pivot(index="sample", columns="design", values=col).dropna()
            if len(pair) and {a, b} <= set(pair.columns):
                x, y = pair[a].to_numpy(float), pair[b].to_numpy(float)
                row[f"{a}/{b}_mean"] = x.mean() / y.mean() if y.mean() else float("nan")
                row[f"{a}_lower_share"] = float(np.mean(x < y))
                row[f"{a}_equal_share"] = float(np.mean(x == y))
        rows.append(row)
    return pd.DataFrame(rows)


def answer(campaign, table):
    """answer.csv: per ``compare`` pair (A, B) and metric column, over the samples where both
    designs ran ok (paired by sample): n, the means of A and B, the difference d = A - B (mean,
    std, p5, p95), the ratio of means A/B, the share of samples where A is lower, and a verdict
    chosen by the samples: "A lower in every sample", "B lower in every sample", "equal in every
    sample", "A lower in k of n samples", or "no paired samples"."""
    import pandas as pd
    ok = table[table["status"] == "ok"]
    units = campaign.metric_units()
    rows = []
    for a, b in campaign.compare:
        both = ok[ok["design"].isin([a, b])]
        for col in campaign.metric_columns():
            pair = both.pivot(index="sample", columns="design", values=col).dropna() \
                if len(both) else pd.DataFrame()
            row = {"A": a, "B": b, "metric": col, "unit": units[col], "n": 0}
            if len(pair) and {a, b} <= set(pair.columns):
                x, y = pair[a].to_numpy(float), pair[b].to_numpy(float)
                d = x - y
                p5, p95 = np.percentile(d, (5, 95))
                lower = int(np.sum(x < y))
                n = len(d)
                verdict = (f"{a} lower in every sample" if lower == n
                           else f"{b} lower in every sample" if np.all(x > y)
                           else "equal in every sample" if np.all(x == y)
                           else f"{a} lower in {lower} of {n} samples")
                row.update(n=n, A_mean=x.mean(), B_mean=y.mean(), diff_mean=d.mean(),
                           diff_std=d.std(ddof=1) if n > 1 else 0.0, diff_p5=p5, diff_p95=p95,
                           ratio=x.mean() / y.mean() if y.mean() else float("nan"),
                           A_lower_share=lower / n, verdict=verdict)
            else:
                row["verdict"] = "no paired samples"
            rows.append(row)
    return pd.DataFrame(rows)


def answer_text(campaign, frame) -> str:
    """The answer for the console and answer.txt: one block per compare pair."""
    if frame.empty:
        return (f"campaign {campaign.name}: no comparison defined (results.compare is empty); "
                "see summary.csv")
    lines = []
    for (a, b), part in frame.groupby(["A", "B"], sort=False):
        n = int(part["n"].max())
        lines.append(f"campaign {campaign.name}: {a} against {b}, paired by sample ({n} "
                     f"samples); difference d = {a} - {b}: mean +- std [p5, p95]")
        for r in part.to_dict("records"):
            head = f"  {r['metric']} [{r['unit']}]: "
            if not r["n"]:
                lines.append(head + r["verdict"])
                continue
            lines.append(head + f"{a} {r['A_mean']:.4g}, {b} {r['B_mean']:.4g}; d = "
                         f"{r['diff_mean']:+.3g} +- {r['diff_std']:.2g} [{r['diff_p5']:+.3g}, "
                         f"{r['diff_p95']:+.3g}], {a}/{b} = {r['ratio']:.3g}; {r['verdict']}")
    return "\n".join(lines)


def _case(campaign, r: dict, ranked_by: str, rank: int, value: float) -> dict:
    drawn = {s.key: r[s.key] for s in campaign.specs}
    return {"ranked_by": ranked_by, "design": r["design"], "rank": rank, "sample": int(r["sample"]),
            "value": value, **drawn,
            "parameters": json.dumps(overrides(campaign, drawn, r["design"])),
            "rerun": f"python -m campaigns rerun {campaign.path} {int(r['sample'])} "
                     f"--design {r['design']}"}


def worst(campaign, table):
    """worst.csv: per ``worst_by`` metric and design, the ``worst_count`` largest values, with
    the drawn values, the exact parameter dict (JSON) and the command that reruns it; then
    every failed run (``ranked_by = failed``)."""
    import pandas as pd
    ok = table[table["status"] == "ok"]
    rows = []
    for col in campaign.worst_by:
        for design in campaign.designs:
            part = ok[ok["design"] == design].sort_values(col, ascending=False, kind="stable")
            for rank, r in enumerate(part.head(campaign.worst_count).to_dict("records"), 1):
                rows.append(_case(campaign, r, col, rank, r[col]))
    for r in table[table["status"] != "ok"].to_dict("records"):
        rows.append(_case(campaign, r, "failed", 0, float("nan")))
    return pd.DataFrame(rows)


def failures(table) -> list[str]:
    """The failed runs grouped by their error (on one line, at most 300 characters), most
    frequent first."""
    failed = table[table["status"] != "ok"]
    if failed.empty:
        return []
    first = failed["error"].fillna("").astype(str).map(lambda e: " ".join(e.split())[:300])
    lines = []
    for message, group in failed.groupby(first, sort=False):
        runs = [f"{int(s)}/{a}" for s, a in zip(group["sample"], group["design"])]
        more = f", ... ({len(runs)} runs)" if len(runs) > 6 else ""
        lines.append((len(runs), f"{len(runs)} x {message or '(no message)'} "
                                 f"[sample/design {', '.join(runs[:6])}{more}]"))
    return [text for _, text in sorted(lines, key=lambda x: -x[0])]


def logged(table) -> list[str]:
    """The runs whose FMUs logged warnings or errors, grouped by what they logged (numbers
    replaced by #, as the master counts repeats), most frequent first."""
    from cosim.fmulog import message_key
    if "fmu_log" not in table.columns:
        return []
    texts = table["fmu_log"].fillna("").astype(str)
    some = table[texts != ""]
    if some.empty:
        return []
    lines = []
    for _, group in some.groupby(texts[texts != ""].map(message_key), sort=False):
        runs = [f"{int(s)}/{a}" for s, a in zip(group["sample"], group["design"])]
        more = f", ... ({len(runs)} runs)" if len(runs) > 6 else ""
        first = " | ".join(str(group["fmu_log"].iloc[0]).splitlines())[:300]
        lines.append((len(runs), f"{len(runs)} x {first} [sample/design {', '.join(runs[:6])}"
                                 f"{more}]"))
    return [text for _, text in sorted(lines, key=lambda x: -x[0])]


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def plots(campaign, table, out: Path) -> list[Path]:
    """box_<metric>.png per metric (one panel per column, one box per design, a near-square
    grid) and scatter_<parameter>.png (each ``scatter`` column against the drawn value)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = table[table["status"] == "ok"]
    designs = list(campaign.designs)
    units = campaign.metric_units()
    written = []
    n = ok["sample"].nunique()
    for metric in campaign.metrics:
        k = len(metric.columns)
        ncols = math.ceil(math.sqrt(k))
        nrows = math.ceil(k / ncols)
        fig, axes = plt.subplots(nrows, ncols, figsize=(4 * ncols, 3 * nrows), squeeze=False)
        for ax in axes.flat[k:]:
            ax.set_visible(False)
        for ax, col, suffix in zip(axes.flat, metric.columns, metric.signal.suffixes):
            ax.boxplot([ok.loc[ok["design"] == a, col].to_numpy(float) for a in designs])
            ax.set_xticks(range(1, len(designs) + 1), designs)  # matplotlib >= 3.8
            ax.set_title(f"{suffix} [{units[col]}]")
            ax.grid(alpha=0.3)
        what = f"{FUNCTIONS[metric.function].description} of {metric.signal.name}"
        fig.suptitle(f"{campaign.name}: {metric.name} = {what}, {n} samples, "
                     f"T = {campaign.stop:g} s")
        fig.tight_layout()
        written.append(_save(fig, out / f"box_{metric.name}.png"))
    cols = list(campaign.scatter)
    for spec in (campaign.random + campaign.grid) if cols else []:
        fig, axes = plt.subplots(1, len(cols), figsize=(4.5 * len(cols), 4), squeeze=False)
        for ax, col in zip(axes[0], cols):
            for design in designs:
                part = ok[ok["design"] == design]
                ax.plot(part[spec.key], part[col], "o", ms=4, alpha=0.7, label=design)
            ax.set_xlabel(spec.label)
            ax.set_ylabel(f"{col} [{units[col]}]")
            ax.set_title(f"{col} [{units[col]}]")
            ax.grid(alpha=0.3)
            ax.legend()
        fig.suptitle(f"{campaign.name}: metrics against {spec.label}")
        fig.tight_layout()
        safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in spec.key)
        written.append(_save(fig, out / f"scatter_{safe}.png"))
    return written


def analyse(campaign, out: Path | str) -> dict:
    """Consolidate the rows and write results.parquet/.csv, summary.csv, worst.csv, plots;
    returns counts ``rows``, ``expected``, ``ok``, ``failed`` and the figures' paths."""
    out = Path(out)
    if not (out / "rows").is_dir():
        raise CampaignError([f"--out {out}: holds no campaign (no rows/ folder); run it first"])
    table = read_rows(out, campaign)
    expected = draw_samples(campaign).shape[0] * len(campaign.designs)
    tmp = out / f".results.{os.getpid()}.tmp.parquet"
    table.to_parquet(tmp, index=False)
    os.replace(tmp, out / "results.parquet")
    atomic_write_text(out / "results.csv", table.to_csv(index=False))
    atomic_write_text(out / "summary.csv", summarize(campaign, table).to_csv(index=False))
    atomic_write_text(out / "worst.csv", worst(campaign, table).to_csv(index=False))
    answered = answer(campaign, table)
    atomic_write_text(out / "answer.csv", answered.to_csv(index=False))
    said = answer_text(campaign, answered)
    atomic_write_text(out / "answer.txt", said + "\n")
    n_ok = int((table["status"] == "ok").sum())
    figures = plots(campaign, table, out) if n_ok else []
    if len(table) < expected:
        log.warning(f"warning: {len(table)} of {expected} runs stored; the summary is partial "
                    "(run again to resume)")
    noted = logged(table)
    if noted:
        n_logged = sum(int(line.split(" x ", 1)[0]) for line in noted)
        log.warning(f"warning: the FMUs logged warnings or errors in {n_logged} of {len(table)} "
                    "runs (results.csv: warnings, fmu_log):\n  " + "\n  ".join(noted))
    lines = failures(table)
    if lines:
        log.warning(f"warning: {len(table) - n_ok} of {len(table)} runs failed (listed in "
                    "worst.csv as ranked_by = failed):\n  " + "\n  ".join(lines))
    log.info(said)
    return {"rows": len(table), "expected": expected, "ok": n_ok,
            "failed": len(table) - n_ok, "figures": [str(p) for p in figures],
            "answer": str(out / "answer.txt")}
