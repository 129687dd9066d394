"""native/pe.py (pefile) on the Windows binaries our dependencies ship: what it reads of a DLL.

The cross-compiled FMU DLLs themselves are checked in tests/test_native_win64.py (opt-in: the
win64 build); these files are there in every environment, so the reader is always tested.
"""
from __future__ import annotations

from pathlib import Path

import fmpy
import pythonfmu
import pytest

from native import pe

PYTHONFMU_DLL = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "win64"
                 / "pythonfmu-export.dll")
FMPY_WIN32 = Path(fmpy.__file__).parent / "logging" / "win32" / "logging.dll"
FMPY_WIN64 = Path(fmpy.__file__).parent / "logging" / "win64" / "logging.dll"
FMI2_CS = ("fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate", "fmi2DoStep",
           "fmi2CancelStep", "fmi2GetStatus", "fmi2SetRealInputDerivatives")


def test_a_win64_fmu_dll_its_machine_name_exports_and_imports():
    image = pe.read(PYTHONFMU_DLL)
    assert (image.machine, image.is_dll, image.pe32_plus) == ("x86-64", True, True)
    assert image.dll_name == "pythonfmu-export.dll"
    assert set(FMI2_CS) <= set(image.exports)
    assert list(image.exports) == sorted(image.exports)
    assert image.imports[0] == "python3.dll" and "KERNEL32.dll" in image.imports
    assert len(image.imports) == len(set(image.imports))


def test_a_win32_dll_is_pe32_i386():
    image = pe.read(FMPY_WIN32)
    assert (image.machine, image.is_dll, image.pe32_plus) == ("i386", True, False)
    assert pe.read(FMPY_WIN64).machine == "x86-64"
    assert image.imports == ("KERNEL32.dll",)


def test_what_is_not_a_pe_image_is_refused_with_the_reason(tmp_path):
    elf = tmp_path / "x.so"
    elf.write_bytes(b"\x7fELF" + bytes(60))
    with pytest.raises(pe.PEError, match="x.so: no MZ header"):
        pe.read(elf)
    dos = tmp_path / "dos.exe"  # an MZ header whose e_lfanew points at no "PE\0\0"
    dos.write_bytes(b"MZ" + bytes(0x3A) + (0x40).to_bytes(4, "little") + b"XX\0\0" + bytes(200))
    with pytest.raises(pe.PEError, match="dos.exe: no PE signature"):
        pe.read(dos)
