"""Where a campaign's runs are kept: one Parquet file per finished run, a manifest, a lock.

``out/rows/s<sample:06d>-<design>.parquet`` holds one run (written to a hidden temporary name,
fsynced, renamed: a kill at any instant leaves the whole row or none), so a campaign resumes by
listing ``rows/``. ``manifest.json`` holds the campaign's fingerprint: rows of another campaign
are never mixed in. Anything in ``rows/`` that is not a row of this campaign is reported and
left alone; a row file that cannot be read is renamed ``*.corrupt``, reported, and recomputed.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
import re
from pathlib import Path

from cosim.recorder import atomic_write_text

from .errors import CampaignError
from .sampling import draw_samples

log = logging.getLogger("campaigns")
ROW = re.compile(r"s(\d{6,})-(.+)\.parquet\Z")
TEMPORARY = re.compile(r"\.s\d{6,}-.+\.parquet\.\d+\.tmp\Z")
KEY_COLUMNS = ("sample", "design", "status")
_warned: set[str] = set()  # each problem with a file is reported once per process


def _warn(message: str) -> None:
    if message not in _warned:
        _warned.add(message)
        log.warning(f"warning: {message}")


def row_path(out: Path, sample: int, design: str) -> Path:
    return Path(out) / "rows" / f"s{sample:06d}-{design}.parquet"


def write_row(out: Path, row: dict) -> Path:
    """Store one finished run atomically: temporary file, fsync, rename, fsync the folder."""
    import pandas as pd
    path = row_path(out, row["sample"], row["design"])
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pd.DataFrame([row]).to_parquet(tmp, index=False)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    return path


def _set_aside(path: Path, why: str) -> None:
    target = path.with_name(path.name + ".corrupt")
    os.replace(path, target)
    _warn(f"{path}: {why}; moved to {target.name}, the run will be recomputed")


def finished_rows(out: Path, campaign) -> dict[tuple[int, str], Path]:
    """``{(sample, design): path}`` of the stored rows of ``campaign``. Removes this module's
    leftover temporary files; reports (and skips) files that are not rows of the campaign;
    sets aside row files whose Parquet footer or key columns are unreadable."""
    import pyarrow.parquet as pq
    rows = Path(out) / "rows"
    done: dict[tuple[int, str], Path] = {}
    if not rows.is_dir():
        return done
    n = campaign.n_samples
    for p in sorted(rows.iterdir()):
        if TEMPORARY.match(p.name):
            p.unlink(missing_ok=True)
            continue
        m = ROW.match(p.name)
        if not p.is_file() or p.name.endswith(".corrupt") or (m is None and p.name[0] == "."):
            continue
        if m is None or int(m[1]) >= n or m[2] not in campaign.designs:
            _warn(f"{p}: not a row of this campaign (rows are s<sample>-<design>.parquet, samples "
                  f"0..{n - 1}, designs {', '.join(campaign.designs)}); ignored")
            continue
        try:
            names = pq.read_schema(p).names
        except Exception as exc:  # noqa: BLE001 - any unreadable file is set aside alike
            _set_aside(p, f"not a readable Parquet file ({type(exc).__name__}: {exc})")
            continue
        missing = [c for c in KEY_COLUMNS if c not in names]
        if missing:
            _set_aside(p, f"lacks the column(s) {', '.join(missing)}")
            continue
        done[(int(m[1]), m[2])] = p
    return done


def read_rows(out: Path, campaign):
    """All stored rows as one DataFrame sorted by sample and design, with every metric column
    (NaN where a run failed). A row whose content contradicts its file name is set aside."""
    import pandas as pd
    frames = []
    for (sample, design), p in sorted(finished_rows(out, campaign).items()):
        try:
            frame = pd.read_parquet(p)
        except Exception as exc:  # noqa: BLE001
            _set_aside(p, f"cannot be read ({type(exc).__name__}: {exc})")
            continue
        if (len(frame) != 1 or frame["sample"].iloc[0] != sample
                or frame["design"].iloc[0] != design):
            _set_aside(p, f"holds {len(frame)} row(s) that are not sample {sample}, design {design}")
            continue
        frames.append(frame)
    columns = ["sample", "design", *(s.key for s in campaign.specs), "status", "error", "wall",
               *campaign.metric_columns()]
    if not frames:
        return pd.DataFrame(columns=columns)
    table = pd.concat(frames, ignore_index=True)
    table = table.reindex(columns=columns + [c for c in table.columns if c not in columns])
    return table.sort_values(["sample", "design"], kind="stable").reset_index(drop=True)


def prepare(campaign, out: Path, if_changed: str = "refuse"):
    """Create ``out``, check or write the manifest, write samples.csv; return the samples.
    If ``out`` holds another campaign (or rows of another .ssp): ``if_changed="refuse"`` raises,
    ``"restart"`` discards those rows and starts over."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "rows").mkdir(exist_ok=True)
    sha = hashlib.sha256(campaign.ssp.read_bytes()).hexdigest()
    manifest = {"name": campaign.name, "campaign_file": str(campaign.path),
                "ssp": str(campaign.ssp), "fingerprint": campaign.fingerprint(sha)}
    mpath = out / "manifest.json"
    if mpath.exists():
        try:
            old = json.loads(mpath.read_text())["fingerprint"]
        except (ValueError, KeyError, TypeError) as exc:
            old = {"manifest": f"unreadable ({type(exc).__name__})"}
        new = json.loads(json.dumps(manifest["fingerprint"]))
        diff = sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
        if diff and if_changed != "restart":
            raise CampaignError([f"{out} holds rows of a different campaign (differs in: "
                                 f"{', '.join(diff)}); use another --out, delete that folder, "
                                 "or pass --if-changed restart"])
        if diff:
            for row in (out / "rows").iterdir():
                if ROW.match(row.name) or row.name.endswith(".parquet.corrupt"):
                    row.unlink()
            mpath.unlink()
    if not mpath.exists():
        atomic_write_text(mpath, json.dumps(manifest, indent=2) + "\n")
    samples = draw_samples(campaign)
    atomic_write_text(out / "samples.csv", samples.to_csv(index=False))
    return samples


class FolderLock:
    """One runner per output folder: an flock on ``out/.lock``, released by the OS however the
    process ends. ``with FolderLock(out): ...``; CampaignError if another runner holds it."""

    def __init__(self, out: Path):
        self.path = Path(out) / ".lock"

    def __enter__(self):
        self.file = open(self.path, "w")
        try:
            fcntl.flock(self.file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.file.close()
            raise CampaignError([f"{self.path.parent}: another campaign runner is using this "
                                 "folder"]) from None
        return self

    def __exit__(self, *exc):
        self.file.close()
