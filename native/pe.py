"""What a Windows PE/COFF image says of itself: machine, exported names, imported DLLs (pefile).

    python -m native.pe build/native-win64/cmake/Plant.dll

Enough to check a cross-compiled FMU binary on Linux (native/cross.py, tests/test_native_win64.py):
which functions leave the DLL and which DLLs it needs at load time (the import directory; delay-
loaded DLLs are listed too). The reading is PyPI's ``pefile`` (only the three data directories
are parsed: ``fast_load``); it cuts a name at 512 characters (``MAX_SYMBOL_NAME_LENGTH``), far
beyond any FMI function's. pefile takes about 27 ms a file where the stdlib reader it replaced
took 0.5 ms (62 DLLs and EXEs of the venv, the same results): a few DLLs a build, so no reason
to keep our own.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import pefile

MACHINES = {0x8664: "x86-64", 0x14C: "i386", 0xAA64: "arm64"}
#: pefile's words for an image that is not PE -> ours (the first check that fails names it)
_NOT_PE = {"DOS Header magic not found.": "no MZ header",
           "Invalid NT Headers signature.": "no PE signature"}


class PEError(ValueError):
    """Not a PE image, or one this reader does not understand."""


@dataclass(frozen=True)
class Image:
    machine: str
    is_dll: bool
    pe32_plus: bool
    dll_name: str            # the export directory's own name ("" without exports)
    exports: tuple[str, ...]  # exported names, sorted (ordinal-only exports are not listed)
    imports: tuple[str, ...]  # DLLs named by the import and delay-import directories, in order


def read(path: Path | str) -> Image:
    try:
        image = pefile.PE(str(path), fast_load=True)
    except pefile.PEFormatError as exc:
        raise PEError(f"{path}: {_NOT_PE.get(exc.value, exc.value)}") from None
    with image:
        image.parse_data_directories(directories=[
            pefile.DIRECTORY_ENTRY[d] for d in ("IMAGE_DIRECTORY_ENTRY_EXPORT",
                                                "IMAGE_DIRECTORY_ENTRY_IMPORT",
                                                "IMAGE_DIRECTORY_ENTRY_DELAY_IMPORT")])
        exported = getattr(image, "DIRECTORY_ENTRY_EXPORT", None)
        dll_name, exports = "", ()
        if exported is not None:
            dll_name = image.get_string_at_rva(exported.struct.Name).decode("ascii")
            exports = tuple(sorted(s.name.decode("ascii") for s in exported.symbols if s.name))
        imports = tuple(entry.dll.decode("ascii")
                        for table in ("DIRECTORY_ENTRY_IMPORT", "DIRECTORY_ENTRY_DELAY_IMPORT")
                        for entry in getattr(image, table, ()))
        machine = image.FILE_HEADER.Machine
        return Image(MACHINES.get(machine, hex(machine)), image.is_dll(),
                     image.OPTIONAL_HEADER.Magic == pefile.OPTIONAL_HEADER_MAGIC_PE_PLUS,
                     dll_name, exports, imports)


def main(argv=None) -> int:
    for path in (argv if argv is not None else sys.argv[1:]):
        image = read(path)
        print(f"{path}: {image.machine} {'DLL' if image.is_dll else 'EXE'} "
              f"{'PE32+' if image.pe32_plus else 'PE32'} {image.dll_name}")
        print(f"  imports ({len(image.imports)}): {', '.join(image.imports)}")
        print(f"  exports ({len(image.exports)}): {', '.join(image.exports)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
