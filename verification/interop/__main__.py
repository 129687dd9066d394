"""The interop matrix's command line (the usage is the package's docstring)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __doc__ as PACKAGE_DOC
from .matrix import build
from .runs import (DEFAULT_HOST, DEFAULT_NATIVE_SSP, DEFAULT_OUT, DEFAULT_SSP, DEFAULT_VENV, ROOT,
                   EngineUnavailable)
from .venv import ensure_cofmupy_venv


def setup_cofmupy(argv: list[str]) -> int:
    """``setup-cofmupy [VENV]``: create CoFmuPy's venv and print its interpreter."""
    try:
        print(ensure_cofmupy_venv(Path(argv[0]) if argv else DEFAULT_VENV))
    except EngineUnavailable as exc:
        print(exc, file=sys.stderr)
        return 1
    return 0


def export_cofmupy(argv: list[str]) -> int:
    """``export cofmupy``: write a CoFmuPy configuration of one case."""
    p = argparse.ArgumentParser(prog="python -m verification.interop export cofmupy",
                                description="write a CoFmuPy configuration of one variant")
    p.add_argument("--ssp", type=Path, default=DEFAULT_SSP)
    p.add_argument("--variant", "--case", dest="case", default="fsmc-nominal",
                   help="the SSD variant (--case: its old name)")
    p.add_argument("--stop", type=float, default=20.0, help="stop time for the FMUs (s)")
    p.add_argument("--out", type=Path, default=ROOT / "build" / "cofmupy")
    a = p.parse_args(argv)
    if not a.ssp.is_file():
        print(f"{a.ssp} not found: run `python build_fmus.py` first", file=sys.stderr)
        return 2
    from verification.export_cofmupy import export
    print(export(a.ssp, a.case, a.out, a.stop))
    return 0


def export_c_host(argv: list[str]) -> int:
    """``export c-host``: write an ``fmi2host --system`` plan of one case and its FMUs."""
    p = argparse.ArgumentParser(prog="python -m verification.interop export c-host",
                                description="write a plan of one variant for "
                                            "`fmi2host --system` (and its FMUs beside it)")
    p.add_argument("--ssp", type=Path, default=DEFAULT_NATIVE_SSP)
    p.add_argument("--variant", "--case", dest="case", default="fsmc-nominal",
                   help="the SSD variant (--case: its old name)")
    p.add_argument("--stop", type=float, default=20.0, help="stop time (s)")
    p.add_argument("--step", type=float, default=1e-3, help="communication step h (s)")
    p.add_argument("--out", type=Path, default=ROOT / "build" / "c-host")
    a = p.parse_args(argv)
    if not a.ssp.is_file():
        print(f"{a.ssp} not found: run `make native` first", file=sys.stderr)
        return 2
    from verification.export_chost import export
    print(export(a.ssp, a.case, a.out, a.stop, a.step))
    return 0


def matrix(argv: list[str]) -> int:
    """The matrix: every engine on one case, written as Markdown to ``--out``."""
    p = argparse.ArgumentParser(prog="python -m verification.interop",
                                description=PACKAGE_DOC.splitlines()[0])
    p.add_argument("--ssp", type=Path, default=DEFAULT_SSP)
    p.add_argument("--variant", "--case", dest="case", default="fsmc-nominal",
                   help="the SSD variant (--case: its old name)")
    p.add_argument("--stop", type=float, default=20.0, help="horizon of the matrix (s)")
    p.add_argument("--step", type=float, default=1e-3, help="communication step h (s)")
    p.add_argument("--short", type=float, default=2.0,
                   help="horizon of the h vs h/2 runs that measure the order (s)")
    p.add_argument("--cofmupy-venv", type=Path, default=DEFAULT_VENV)
    p.add_argument("--native-ssp", type=Path, default=DEFAULT_NATIVE_SSP,
                   help="the native FMUs' SSP, for the c-host row (make native)")
    p.add_argument("--host", type=Path, default=DEFAULT_HOST,
                   help="fmi2host with its system mode, for the c-host row (make c-host)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    a = p.parse_args(argv)
    if not a.ssp.is_file():
        print(f"{a.ssp} not found: run `python build_fmus.py` first", file=sys.stderr)
        return 2
    m, notes = build(a.ssp, a.case, a.stop, a.step, a.short, a.cofmupy_venv,
                     native_ssp=a.native_ssp, host=a.host)
    text = m.markdown(notes)
    from cosim.recorder import atomic_write_text
    a.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(a.out, text)
    print(text)
    print(f"wrote {a.out}")
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["setup-cofmupy"]:
        return setup_cofmupy(argv[1:])
    if argv[:2] == ["export", "cofmupy"]:
        return export_cofmupy(argv[2:])
    if argv[:2] == ["export", "c-host"]:
        return export_c_host(argv[2:])
    return matrix(argv)


if __name__ == "__main__":
    sys.exit(main())
