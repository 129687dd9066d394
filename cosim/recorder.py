"""Recorders: where the master puts the values of each communication point.

A recorder has three methods: ``open(columns, units)``, ``record(t, row)`` (``row`` is a fresh
array the recorder may keep) and ``close(status)``. ``CsvRecorder`` streams to disk (memory stays
flat in the run length) and is atomic: rows go to ``<name>.partial`` which is renamed to the
final name when the run ends, and a sidecar ``<name>.json`` tells whether the run completed, and
if not, which FMU failed when and why. ``MemoryRecorder`` keeps numpy arrays, for tests and the library API.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np


class MemoryRecorder:
    """Keeps every row in memory; ``result()`` returns ``{column: array}`` plus ``time``."""

    def open(self, columns: list[str], units: list[str]) -> None:
        self.columns, self.units = list(columns), list(units)
        self._time, self._rows = [], []
        self.status: dict = {}

    def record(self, t: float, row: np.ndarray) -> None:
        self._time.append(t)
        self._rows.append(row)  # the master hands over a fresh array each step

    def close(self, status: dict) -> None:
        self.status = status

    def result(self) -> dict[str, np.ndarray]:
        """Columns as arrays, ``time`` first."""
        data = np.array(self._rows).reshape(len(self._rows), len(self.columns))
        out = {"time": np.array(self._time)}
        out.update({c: data[:, i] for i, c in enumerate(self.columns)})
        return out


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a hidden, process-unique temporary file and a rename,
    so a reader never sees half a file and two writers never share a temporary; return path."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
    return path


class CsvRecorder:
    """Streams rows to a CSV whose header is ``name [unit]``, with full float precision."""

    def __init__(self, path: Path | str, flush_every: int = 1000):
        self.path = Path(path)
        self.flush_every = flush_every

    @property
    def sidecar(self) -> Path:
        """The JSON status file written beside the CSV."""
        return self.path.with_suffix(".json")

    def open(self, columns: list[str], units: list[str]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._partial = self.path.with_name(self.path.name + ".partial")
        self._file = open(self._partial, "w", buffering=1 << 20)
        header = ["time [s]"] + [f"{c} [{u}]" if u else c for c, u in zip(columns, units)]
        self._file.write(",".join(header) + "\n")
        self._rows = 0

    def record(self, t: float, row: np.ndarray) -> None:
        self._file.write(repr(t) + "," + ",".join(map(repr, row.tolist())) + "\n")
        self._rows += 1
        if self._rows % self.flush_every == 0:
            self._file.flush()

    def close(self, status: dict) -> None:
        self._file.close()
        os.replace(self._partial, self.path)
        atomic_write_text(self.sidecar, json.dumps({**status, "rows": self._rows,
                                                    "csv": self.path.name}, indent=2) + "\n")


def read_csv(path: Path | str) -> dict[str, np.ndarray]:
    """Read a CsvRecorder file back as ``{column name without unit: array}``."""
    with open(path) as f:
        header = f.readline().rstrip("\n").split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    names = [h.split(" [")[0] for h in header]
    return {n: data[:, i] for i, n in enumerate(names)}
