"""Recorders (libcosim's observers): where the master puts the values of each communication point.

A recorder is anything with the three methods of ``Recorder`` (a ``typing.Protocol``; the master
checks them before a run starts): ``open(columns, units)``, ``record_block(times, rows)`` and
``close(status)``. The master keeps the rows of a block of communication points (256) in a
preallocated block and hands them over together (``times`` and the 2-D ``rows``, fresh arrays
the recorder may keep), which costs a fraction of one call per row. Every row reaches the
recorder before its ``close``, also when a run fails. A recorder that fails raises OSError, with
an attribute ``time`` (s) if it knows the row whose write failed (the master's RecordingError
names it). The two recorders here also take one row at a time (``record(t, row)``), for
programs that write a CSV themselves.
``MemoryRecorder`` keeps numpy arrays, for tests and the library API. ``CsvRecorder`` streams
to disk (memory stays flat in the run length) and is

* *cheap*: rows are copied into a preallocated block, column by column, and each full block is
  formatted by Arrow's C++ CSV writer (``pyarrow.csv``: each double as the shortest text that
  reads back as the same double, like Python's ``repr``, about 0.2 us a number against 1 us
  for ``%.17g``) and written with one system call, instead of one text join per row;
* *atomic*: rows go to ``<name>.partial``, renamed to the final name when the run ends, with a
  sidecar ``<name>.json`` that says whether the run completed, and if not what happened (which
  FMU failed when and why, an interruption, a full disk) and how many rows the file holds;
* *exclusive*: the ``.partial`` file is locked (``fcntl.flock``) for the whole run, so a second
  run into the same file is refused with ``OutputError`` instead of mixing its rows or its
  sidecar with the first one's; a run that starts removes the previous result of that name, so
  a CSV and a sidecar of two different runs are never side by side;
* *whole rows only*: a block that cannot be written (ENOSPC) is cut off again, so the file
  holds whole rows, as many as the sidecar says.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

try:
    import fcntl
except ImportError:  # pragma: no cover - not on Windows: runs into one file are not locked
    fcntl = None


class OutputError(ValueError):
    """The output file cannot be written (used by another run, not writable): nothing ran."""


@runtime_checkable
class Recorder(Protocol):
    """What the master calls on a recorder (module docstring): ``open`` once before the first
    row, ``record_block`` for every block of rows, ``close`` once with the run's status."""

    def open(self, columns: list[str], units: list[str]) -> None:
        """Start a run of these columns (``Component.variable``) and their units."""

    def record_block(self, times: np.ndarray, rows: np.ndarray) -> None:
        """Take rows (shape (len(times), len(columns))) of the communication points ``times``
        (s); both are fresh arrays the recorder may keep."""

    def close(self, status: dict) -> None:
        """End the run: ``status["complete"]``, and what failed, where and when if not."""


def check_recorder(recorder) -> None:
    """TypeError naming what ``recorder`` lacks of the ``Recorder`` interface."""
    missing = [m for m in ("open", "record_block", "close")
               if not callable(getattr(recorder, m, None))]
    if missing:
        raise TypeError(f"recorder {type(recorder).__name__}: has no {', '.join(missing)} "
                        "(a recorder implements cosim.recorder.Recorder: open, record_block, "
                        "close)")


class Result(dict):
    """``{"time": array, "Component.variable": array, ...}`` with the run's ``status`` (the
    dict a CSV's sidecar holds: ``complete``, ``warnings``, ``errors``, ...) and ``log``, what
    the FMUs logged (``cosim.fmulog``: one dict per distinct message, with its count and first
    and last time). The keys are the columns only, so it compares and iterates as before."""

    status: dict
    log: list

    def __init__(self, columns: dict, status: dict | None = None):
        super().__init__(columns)
        self.status = dict(status or {})
        self.log = list(self.status.get("log", []))

    @property
    def warnings(self) -> int:
        """How many fmi2Warning messages the FMUs logged during the run."""
        return int(self.status.get("warnings", 0))


class MemoryRecorder:
    """Keeps every row in memory; ``result()`` returns ``{column: array}`` plus ``time`` (a
    ``Result``, which also carries the run's status and the FMUs' log)."""

    def open(self, columns: list[str], units: list[str]) -> None:
        self.columns, self.units = list(columns), list(units)
        self._time, self._rows = [], []
        self.status: dict = {}

    def record(self, t: float, row: np.ndarray) -> None:
        self.record_block(np.array([t]), row.reshape(1, -1))

    def record_block(self, times: np.ndarray, rows: np.ndarray) -> None:
        self._time.append(times)
        self._rows.append(rows)  # the master hands over fresh arrays

    def close(self, status: dict) -> None:
        self.status = status

    def result(self) -> Result:
        """Columns as arrays, ``time`` first, with the status of ``close`` (``Result``)."""
        n = len(self.columns)
        data = np.concatenate(self._rows) if self._rows else np.zeros((0, n))
        out = {"time": np.concatenate(self._time) if self._time else np.zeros(0)}
        out.update({c: data[:, i] for i, c in enumerate(self.columns)})
        return Result(out, self.status)


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a hidden, process-unique temporary file and a rename,
    so a reader never sees half a file and two writers never share a temporary; return path.
    On failure (OSError) the temporary file is removed and ``path`` is left as it was."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise
    return path


class CsvRecorder:
    """Streams rows to a CSV whose header is ``name [unit]``, in blocks of ``block_rows``
    rows, with full float precision (see the module docstring)."""

    def __init__(self, path: Path | str, block_rows: int = 4096):
        self.path = Path(path)
        self.block_rows = block_rows
        self._fd: int | None = None

    @property
    def sidecar(self) -> Path:
        """The JSON status file written beside the CSV."""
        return self.path.with_suffix(".json")

    @property
    def partial(self) -> Path:
        """Where the rows go while the run lasts."""
        return self.path.with_name(self.path.name + ".partial")

    def open(self, columns: list[str], units: list[str]) -> None:
        """Lock and start ``<name>.partial`` (OutputError if busy or not writable) and remove
        the previous result of this name."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fd = self._lock()
            os.ftruncate(self._fd, 0)
            self.path.unlink(missing_ok=True)
            self.sidecar.unlink(missing_ok=True)
            # one row per column (time first): each column of a block is contiguous, so Arrow
            # reads it without a copy
            self._block = np.empty((len(columns) + 1, self.block_rows))
            self._text = CsvText(len(columns) + 1, self.block_rows)
            self._pending = 0  # rows in the block, not yet written
            self._rows, self._size, self._last_time = 0, 0, None
            self._failed: OSError | None = None
            header = ["time [s]"] + [f"{c} [{u}]" if u else c for c, u in zip(columns, units)]
            self._write((",".join(header) + "\n").encode())
        except OSError as exc:
            if self._fd is not None:  # ours (locked): nothing of this run may stay behind
                self.partial.unlink(missing_ok=True)
            self._release()
            raise OutputError(f"cannot write {self.partial}: {exc.strerror or exc}") from None

    def _lock(self) -> int:
        """An open, locked descriptor of ``self.partial`` (the same file as the path names)."""
        for _ in range(10):
            fd = os.open(self.partial, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0),
                         0o644)
            if fcntl is None:
                return fd
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise OutputError(f"{self.path}: another run is writing it (its "
                                  f"{self.partial.name} is locked); wait for that run or "
                                  "choose another output folder or name") from None
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.partial))
            except FileNotFoundError:
                same = False
            if same:
                return fd
            os.close(fd)  # the run that held it renamed it meanwhile: take the new file
        raise OutputError(f"{self.partial}: could not be locked (renamed 10 times meanwhile)")

    def _release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def _write(self, data: bytes | memoryview) -> None:
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(self._fd, view):]
        except OSError as exc:
            self._failed = exc
            try:  # cut the incomplete block off again: the file holds whole rows only
                os.ftruncate(self._fd, self._size)
                os.lseek(self._fd, self._size, os.SEEK_SET)
            except OSError:
                pass
            raise
        self._size += len(data)

    def record(self, t: float, row: np.ndarray) -> None:
        i = self._pending
        self._block[0, i] = t
        self._block[1:, i] = row
        self._pending = i + 1
        if self._pending == self.block_rows:
            self._flush()

    def record_block(self, times: np.ndarray, rows: np.ndarray) -> None:
        done = 0
        while done < len(times):
            i = self._pending
            take = min(self.block_rows - i, len(times) - done)
            self._block[0, i:i + take] = times[done:done + take]
            self._block[1:, i:i + take] = rows[done:done + take].T
            self._pending, done = i + take, done + take
            if self._pending == self.block_rows:
                self._flush()

    def _flush(self) -> None:
        n, self._pending = self._pending, 0
        if n == 0:
            return
        try:
            self._write(self._text(self._block[:, :n]))
        except OSError as exc:
            exc.time = float(self._block[0, n - 1])  # the master names this row's time
            raise
        self._rows += n
        self._last_time = float(self._block[0, n - 1])

    def close(self, status: dict) -> None:
        """Write the last rows and the sidecar, then rename the CSV to its final name.

        If a write failed (now or during the run) the sidecar says ``complete: false`` with
        the error, and the OSError is raised after it is written. If the sidecar itself
        cannot be written the rows stay in ``.partial`` (no CSV under the final name without
        its sidecar) and an OSError says so."""
        if self._fd is None:
            return
        error = None  # a write that fails now (one that failed in record was raised there)
        try:
            if self._failed is None:
                try:
                    self._flush()
                except OSError as exc:
                    error = exc
            final = {**status, "rows": self._rows, "last_time": self._last_time,
                     "csv": self.path.name}
            if self._failed is not None:
                final.update(complete=False, recorder_error=str(self._failed))
                final.setdefault("reason", "recorder")
            try:
                atomic_write_text(self.sidecar, json.dumps(final, indent=2) + "\n")
            except OSError as exc:
                raise OSError(exc.errno, f"the status sidecar {self.sidecar} could not be "
                              f"written ({exc.strerror or exc}); the {self._rows} rows so far "
                              f"stay in {self.partial}") from None
            os.replace(self.partial, self.path)
        finally:
            self._release()
        if error is not None:
            raise error


#: Bytes a field may take: the longest shortest-round-trip text of a double is 25 characters
#: (``-0.0000012345678901234567``, ``-2.2250738585072014e-308`` is 24), plus its separator;
#: rounded up, so that a block always fits its buffer.
FIELD_BYTES = 32


class CsvText:
    """Formats blocks of up to ``max_rows`` rows of ``n_columns`` columns as CSV text
    (``csv_text``) into one buffer allocated once. A new buffer per block (and its copy into
    a bytes object) cost a few thousand page faults per run, as much system time as a tenth of
    the formatting."""

    def __init__(self, n_columns: int, max_rows: int):
        import pyarrow as pa
        self._buffer = pa.allocate_buffer(FIELD_BYTES * max(1, n_columns) * max(1, max_rows))
        self._names = [str(i) for i in range(n_columns)]  # Arrow's columns need names; unwritten

    def __call__(self, columns: np.ndarray) -> memoryview:
        """The text of ``columns`` (2-D, one row of the array per CSV column), valid until the
        next call."""
        import pyarrow as pa
        import pyarrow.csv as pa_csv
        table = pa.Table.from_arrays([pa.array(c) for c in columns], names=self._names)
        writer = pa.FixedSizeBufferWriter(self._buffer)
        pa_csv.write_csv(table, writer, pa_csv.WriteOptions(include_header=False))
        return memoryview(self._buffer)[:writer.tell()]


def csv_text(columns: np.ndarray) -> bytes:
    """CSV rows (no header) of ``columns`` (2-D, one row of the array per CSV column): every
    double as its shortest round-trip text (``0``, ``0.1``, ``-1e-300``, ``nan``, ``inf``), by
    Arrow's CSV writer."""
    return bytes(CsvText(*columns.shape)(columns))


def read_csv(path: Path | str) -> dict[str, np.ndarray]:
    """Read a CsvRecorder file back as ``{column name without unit: array}`` (float64).

    Parsed by Arrow's multithreaded CSV reader; every field must be a number (``nan`` and
    ``inf`` included): an empty field, text or a short row raises ValueError naming the file."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    with open(path) as f:
        header = f.readline().rstrip("\n").split(",")
    names = [h.split(" [")[0] for h in header]
    keys = [str(i) for i in range(len(names))]  # names may repeat; Arrow's columns may not
    try:
        table = pa_csv.read_csv(
            path, read_options=pa_csv.ReadOptions(skip_rows=1, column_names=keys),
            convert_options=pa_csv.ConvertOptions(
                column_types={k: pa.float64() for k in keys}, null_values=[],
                strings_can_be_null=False, quoted_strings_can_be_null=False))
    except pa.ArrowInvalid as exc:
        raise ValueError(f"{path}: {exc}") from None
    return {n: table.column(k).to_numpy() for n, k in zip(names, keys)}
