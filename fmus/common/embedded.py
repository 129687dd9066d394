"""What an FMU does for itself inside the native wrapper of pythonfmu 0.7.0 (standard library only).

Every FMU's staged slave script (``build_fmus.stage``) starts with ``wrap_script``'s prologue:

    from fmucommon_<tag>.embedded import guard as _fmu_guard
    with _fmu_guard("Plant", globals()):
        import numpy as np
        ...                       # the script's own top-level imports, unchanged

The guard does two things, both about hosts that are not Python programs (docs/fmus.md, "C
hosts"); in a Python host (fmpy, libcosimpy, our master) the first is harmless and the second
rarely matters:

1. **An import error is reported on stderr.** pythonfmu's wrapper imports the slave script in
   ``fmi2Instantiate`` (``findClass`` in ``PySlaveInstance.cpp``); if that raises, it logs
   "Fatal py exception encountered: [ctor] findClass" through the FMI logger and returns NULL.
   The wrapper's logger drops every message while ``loggingOn`` is false, fmi2Fatal included, so
   a user who has not switched logging on sees only that instantiation failed. The guard writes
   what is missing, the interpreter that looked for it and what to do to stderr, whatever
   ``loggingOn`` says, and re-raises (the FMU fails as before). FMI 2.0 has no channel for this:
   its logger "should only be called for log categories that were enabled" (FMI 2.0.5,
   section 2.1.5), and the wrapper would drop the message anyway.

2. **The heap corruption at host exit is avoided.** The wrapper keeps its interpreter state in a
   static ``std::shared_ptr<PyState> pyState`` and releases it twice: a library with
   ``STB_GNU_UNIQUE`` symbols (this one has 26) is never unloaded by ``dlclose``, so the
   pointer's static destructor runs among the process's exit handlers (``__cxa_atexit``; it
   destroys the state: ``Py_Finalize`` in the wrapper's thread, then frees the control block),
   and then ``_dl_fini`` calls the wrapper's ``__attribute__((destructor))``
   ``finalizePythonInterpreter``, whose ``pyState = nullptr`` decrements the use count inside
   the freed block. glibc notices that write later, if the block sits in a doubly linked bin,
   and aborts ("corrupted double-linked list", "free(): corrupted unsorted chunks"). The guard
   registers ``finalizePythonInterpreter`` itself as an exit handler (``__cxa_atexit``); exit
   handlers run in reverse order of registration, and the wrapper registered its destructor when
   the library was loaded, before any script ran, so ours runs first: it releases the state once,
   in order, and leaves a null pointer for the two later calls. The library is also pinned
   (``RTLD_NODELETE``) so that the handler's code is still mapped at exit.
"""
from __future__ import annotations

import ctypes
import os
import re
import sys

_GUARDED: set[str] = set()  # libraries whose exit handler is registered (once per process)


class guard:  # noqa: N801 - used as a ``with`` statement in the staged script
    """Context manager around the staged script's imports (see the module docstring)."""

    def __init__(self, identifier: str, module_globals: dict):
        self.identifier = identifier
        self.script = module_globals.get("__file__")

    def __enter__(self):
        try:
            register_exit_guard(self.identifier, self.script)
        except Exception:  # never let the guard itself stop an FMU
            pass
        return self

    def __exit__(self, kind, exc, tb):
        if kind is not None and issubclass(kind, ImportError):
            try:
                report_import_error(self.identifier, exc)
            except Exception:
                pass
        return False  # re-raise: the FMU fails as it would without the guard


def library_path(identifier: str, script: str | None) -> str | None:
    """``binaries/linux64/<identifier>.so`` beside the ``resources`` folder holding ``script``."""
    if not script:
        return None
    fmu = os.path.dirname(os.path.dirname(os.path.abspath(script)))
    return os.path.join(fmu, "binaries", "linux64", identifier + ".so")


def register_exit_guard(identifier: str, script: str | None) -> bool:
    """Register the FMU library's ``finalizePythonInterpreter`` as an exit handler, once per
    library and process. Only on Linux, and only if this process has loaded that library (not
    when the script is imported by a build or a test): returns whether it registered."""
    so = library_path(identifier, script)
    if sys.platform != "linux" or so is None or so in _GUARDED:
        return False
    try:  # RTLD_NOLOAD: only a library already loaded; RTLD_NODELETE: keep it mapped until exit
        lib = ctypes.CDLL(so, mode=os.RTLD_NOW | os.RTLD_NOLOAD | os.RTLD_NODELETE)
        finalize = lib.finalizePythonInterpreter
    except (OSError, AttributeError):
        return False
    cxa_atexit = ctypes.CDLL(None).__cxa_atexit
    cxa_atexit.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    cxa_atexit.restype = ctypes.c_int
    # void f(void *arg) called as f(NULL): an extra argument register is harmless on x86-64 and
    # aarch64. dso_handle NULL: run at exit() only, never by a dlclose.
    if cxa_atexit(ctypes.cast(finalize, ctypes.c_void_p), None, None) != 0:
        return False
    _GUARDED.add(so)
    return True


def report_import_error(identifier: str, exc: BaseException) -> None:
    """Write what could not be imported, by which interpreter, and what to do, to stderr."""
    missing = getattr(exc, "name", None)
    need = {"numpy": "numpy", "pinocchio": "pin"}.get((missing or "").split(".")[0])
    lines = [
        f"{identifier}.fmu: cannot load its Python code: {type(exc).__name__}: {exc}",
        f"  This FMU runs in the Python interpreter of the host process: Python "
        f"{sys.version.split()[0]}, sys.prefix = {sys.prefix}, sys.executable = "
        f"{sys.executable or '(none)'}",
        "  site-packages = " + os.pathsep.join(_site_packages())
        + (f", PYTHONPATH = {os.environ['PYTHONPATH']}" if os.environ.get("PYTHONPATH") else ""),
        "  It needs numpy and pin (pinocchio) importable there"
        + (f" ({missing!r} is missing: pip install {need})." if need else "."),
        "  To use a virtual environment that has them, start the tool with <venv>/bin first on "
        "PATH, or with PYTHONEXECUTABLE=<venv>/bin/python (PYTHONPATH alone skips the .pth files "
        "that make pinocchio importable); see 'C hosts' in docs/fmus.md.",
    ]
    text = "\n".join(lines) + "\n"
    stream = sys.stderr
    if stream is not None:
        stream.write(text)
        stream.flush()
    else:
        os.write(2, text.encode("utf-8", "replace"))


def _site_packages() -> list[str]:
    """The site directories the interpreter took (its prefix's; their .pth files were read)."""
    try:
        import site
        return list(site.getsitepackages())
    except Exception:
        return ["(unknown)"]


# -- build time (build_fmus.stage) ---------------------------------------------------------------
_IMPORT = re.compile(r"^(import|from)\s+\S")


def wrap_script(text: str, identifier: str, common_name: str) -> str:
    """Put the script's first block of top-level imports under ``guard`` (see the docstring).

    The block runs from the first top-level ``import``/``from`` line to the last import line
    before any other top-level statement; continuation lines, blank lines and comments inside
    it are indented with it. ``from __future__`` imports stay where they are."""
    lines = text.splitlines(keepends=True)
    first = next((i for i, line in enumerate(lines)
                  if _IMPORT.match(line) and not line.startswith("from __future__")), None)
    if first is None:
        raise ValueError(f"{identifier}: the slave script has no top-level import to guard")
    last, depth = first, 0
    for i in range(first, len(lines)):
        line = lines[i]
        top_level = depth == 0 and line[:1] not in ("", " ", "\t", "\n", "#", ")")
        if top_level and not _IMPORT.match(line):
            break
        depth += line.count("(") - line.count(")")
        if _IMPORT.match(line) or depth > 0 or line.lstrip().startswith(")"):
            last = i
    block = ["    " + line if line.strip() else line for line in lines[first:last + 1]]
    prologue = [f"from {common_name}.embedded import guard as _fmu_guard  # docs/fmus.md, C hosts\n",
                f"with _fmu_guard({identifier!r}, globals()):\n"]
    return "".join(lines[:first] + prologue + block + lines[last + 1:])
