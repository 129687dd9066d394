"""What the FMUs log, first-class: printed as it happens, counted, kept with the run's status.

Every message an FMU sends to the master's logger callback goes to the run's ``RunLog``, which

* *counts* it under the key (FMU, status, category, text with its numbers replaced by ``#``):
  a message that differs only in a time or a value (``t = 1.234 s: joint th2 = 0.51 rad``) is
  the same message repeated; a number that is part of a word (``th2``, ``q0``) is kept, so the
  same warning about two joints is two messages. Each entry keeps its first and last text, its
  count, and the communication points (s) of its first and last occurrence: the point of the
  call during which the FMU logged it (during fmi2DoStep from t_n: t_n; during the exchange
  after that step: t_n+1; during initialization: the start time);
* *prints* the first occurrence of each entry at once, on stderr, if its status is at least
  the console level (``LogOptions.level``, default ``warning``), and at the end of the run one
  line per entry that was repeated, with its count and its first and last time;
* gives the run's status (the CSV's sidecar, ``cosim.simulate``'s ``result.status``) the
  entries (``log``) and the counts ``warnings`` (fmi2Warning messages) and ``errors``
  (fmi2Discard, fmi2Error, fmi2Fatal): a run that completed with warnings says
  ``"complete": true, "warnings": N``.

Messages with status fmi2OK are kept and printed only at level ``info``. Warnings and errors
are counted (and kept) whatever the level: the level chooses what reaches the console.
``LogOptions.categories`` are passed to every FMU with fmi2SetDebugLogging (each FMU gets the
ones its model description declares; a category no FMU declares is refused, naming the
declared ones). At most ``MAX_ENTRIES`` distinct entries are kept; further distinct messages are
only counted (``log_overflow`` in the status).
"""
from __future__ import annotations

import difflib
import re
import sys
from dataclasses import dataclass, field
from typing import Callable

#: FMI 2.0 statuses, by their number, as the log names them.
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")
#: Console levels: the lowest status printed ("info" is fmi2OK; "none" prints nothing).
LEVELS = {"info": 0, "warning": 1, "discard": 2, "error": 3, "fatal": 4, "none": 99}
MAX_ENTRIES = 1000
#: A number that is not part of a word: ``1.5``, ``-3e-05``, ``nan``, ``inf`` (not ``th2``).
_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf)(?![\w])")


def message_key(text: str) -> str:
    """The text a repeated message is counted under: numbers replaced by ``#``."""
    return _NUMBER.sub("#", text)


def status_name(status: int) -> str:
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)


def _number(name: str) -> int:
    return STATUS_NAMES.index(name) if name in STATUS_NAMES else int(name)


@dataclass(frozen=True)
class LogOptions:
    """What of the FMUs' logs reaches the console, and which categories the FMUs log.

    ``level``: a key of ``LEVELS`` (default ``"warning"``). ``categories``: the
    fmi2SetDebugLogging categories (None: the FMUs' default, every category). ``console``:
    False prints nothing (the messages are still counted and kept)."""

    level: str = "warning"
    categories: tuple[str, ...] | None = None
    console: bool = True

    def __post_init__(self):
        if self.level not in LEVELS:
            raise ValueError(f"log level {self.level!r}: must be one of {', '.join(LEVELS)}")
        if self.categories is not None:
            bad = [c for c in self.categories if not isinstance(c, str) or not c]
            if bad or isinstance(self.categories, str):
                raise ValueError(f"log categories {self.categories!r}: must be a list of "
                                 "category names")


def log_options(spec) -> LogOptions:
    """``spec`` as LogOptions: None (the defaults), a LogOptions, a dict of its fields, or a
    text ``LEVEL`` or ``LEVEL:CATEGORY,CATEGORY`` (``--log info:logStatusWarning,logAll``;
    ``:CATEGORY,...`` keeps the default level). ValueError names what is wrong."""
    if spec is None:
        return LogOptions()
    if isinstance(spec, LogOptions):
        return spec
    if isinstance(spec, dict):
        unknown = set(spec) - {"level", "categories", "console"}
        if unknown:
            raise ValueError(f"log = {spec!r}: unknown key(s) {', '.join(sorted(unknown))} "
                             "(level, categories, console)")
        categories = spec.get("categories")
        return LogOptions(spec.get("level", "warning"),
                          None if categories is None else tuple(categories),
                          spec.get("console", True))
    if isinstance(spec, str):
        level, colon, names = spec.partition(":")
        categories = tuple(n.strip() for n in names.split(",")) if colon else None
        if categories is not None and not all(categories):
            raise ValueError(f"log {spec!r}: an empty category name (LEVEL:CATEGORY,CATEGORY)")
        return LogOptions(level.strip() or "warning", categories)
    raise ValueError(f"log = {spec!r}: give a level ({', '.join(LEVELS)}), "
                     "'LEVEL:CATEGORY,...', a dict or a cosim.LogOptions")


def debug_categories(options: LogOptions, declared: dict[str, list[str]]) -> tuple[dict, list]:
    """Per FMU the categories to pass to fmi2SetDebugLogging (of ``declared``, FMU -> its
    LogCategories), and the problems: a requested category that no FMU declares (with the
    nearest declared names). None for an FMU: leave it as instantiated (every category)."""
    if options.categories is None:
        return {name: None for name in declared}, []
    every = sorted({c for cats in declared.values() for c in cats})
    problems = []
    for c in options.categories:
        if c not in every:
            near = difflib.get_close_matches(c, every, n=3)
            problems.append(f"log category {c!r}: no FMU declares it"
                            + (f"; nearest: {', '.join(near)}" if near else "")
                            + f" (declared: {', '.join(every) or 'none'})")
    return {name: [c for c in options.categories if c in cats]
            for name, cats in declared.items()}, problems


@dataclass
class Entry:
    """One message of one FMU, with how often it came (``count``) and when (s)."""

    component: str
    status: str
    category: str
    message: str
    count: int = 1
    first_time: float | None = None
    last_time: float | None = None
    last_message: str = ""

    def as_dict(self) -> dict:
        return {"component": self.component, "status": self.status,
                "category": self.category, "message": self.message, "count": self.count,
                "first_time": self.first_time, "last_time": self.last_time,
                **({"last_message": self.last_message}
                   if self.last_message != self.message else {})}

    def line(self) -> str:
        """How the console shows it."""
        when = "" if self.first_time is None else f" at t = {self.first_time:.9g} s"
        return f"{self.component}: FMU {self.status}{when}: {_own(self.component, self.message)}"


def _own(component: str, text: str) -> str:
    """The text without the component's name in front (pythonfmu slaves write it there)."""
    return text[len(component) + 2:] if text.startswith(f"{component}: ") else text


@dataclass
class RunLog:
    """The messages of one run's FMUs (module docstring). ``time()`` gives the communication
    point a message arrives at (set by the execution); ``print`` where console lines go."""

    options: LogOptions = field(default_factory=LogOptions)
    time: Callable[[], float | None] = lambda: None
    print: Callable[[str], None] | None = None

    def __post_init__(self):
        self.entries: dict[tuple, Entry] = {}
        self.overflow = 0
        self.keep_ok = LEVELS[self.options.level] == 0  # fmi2OK messages: at level info only
        self.threshold = LEVELS[self.options.level] if self.options.console else LEVELS["none"]
        if self.print is None:
            self.print = lambda line: print(line, file=sys.stderr, flush=True)

    def add(self, component: str, status: int, category: str, text: str) -> None:
        """One message from an FMU's logger callback."""
        if status < 1 and not self.keep_ok:
            return
        key = (component, status, category, message_key(text))
        entry = self.entries.get(key)
        t = self.time()
        if entry is not None:
            entry.count += 1
            entry.last_time, entry.last_message = t, text
            return
        if len(self.entries) >= MAX_ENTRIES:
            self.overflow += 1
            return
        entry = self.entries[key] = Entry(component, status_name(status), category, text, 1, t,
                                          t, text)
        if status >= self.threshold:
            self.print(entry.line())

    def count(self, *statuses: str) -> int:
        """Messages (repeats included) of these statuses."""
        return sum(e.count for e in self.entries.values() if e.status in statuses)

    def status(self) -> dict:
        """What the run's status holds of the log: ``warnings``, ``errors``, ``log``."""
        out = {"warnings": self.count("warning"),
               "errors": self.count("discard", "error", "fatal"),
               "log": [e.as_dict() for e in self.entries.values()]}
        if self.overflow:
            out["log_overflow"] = self.overflow
        return out

    def summary(self) -> list[str]:
        """Console lines for the entries that were repeated (printed at the end of a run)."""
        lines = []
        for e in self.entries.values():
            if e.count > 1 and _number(e.status) >= self.threshold:
                lines.append(f"{e.component}: FMU {e.status} x {e.count} from t = "
                             f"{e.first_time:.9g} s to {e.last_time:.9g} s: "
                             f"{_own(e.component, e.message)}" if e.first_time is not None
                             else f"{e.component}: FMU {e.status} x {e.count}: "
                             f"{_own(e.component, e.message)}")
        return lines
