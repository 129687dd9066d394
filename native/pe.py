"""A tiny reader of Windows PE/COFF images (stdlib only): machine, exported names, imported DLLs.

    python native/pe.py build/native-win64/cmake/Plant.dll

Enough to check a cross-compiled FMU binary on Linux (native/cross.py, tests/test_native_win64.py):
which functions leave the DLL and which DLLs it needs at load time (the import directory; delay-
loaded DLLs are listed too). Layout: Microsoft's "PE Format" specification (DOS header ->
"PE\\0\\0" -> COFF header -> optional header with its data directories -> section table).
"""
from __future__ import annotations

import struct
import sys
from dataclasses import dataclass
from pathlib import Path

MACHINES = {0x8664: "x86-64", 0x14C: "i386", 0xAA64: "arm64"}
EXPORT, IMPORT, DELAY_IMPORT = 0, 1, 13  # data directory indices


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
    data = Path(path).read_bytes()
    if data[:2] != b"MZ":
        raise PEError(f"{path}: no MZ header")
    pe = struct.unpack_from("<I", data, 0x3C)[0]
    if data[pe:pe + 4] != b"PE\0\0":
        raise PEError(f"{path}: no PE signature")
    machine, nsections, _, _, _, opt_size, characteristics = struct.unpack_from("<HHIIIHH", data, pe + 4)
    opt = pe + 24
    magic = struct.unpack_from("<H", data, opt)[0]
    if magic not in (0x10B, 0x20B):
        raise PEError(f"{path}: unknown optional header magic {magic:#x}")
    plus = magic == 0x20B
    ndirs = struct.unpack_from("<I", data, opt + (108 if plus else 92))[0]
    dirs_at = opt + (112 if plus else 96)
    dirs = [struct.unpack_from("<II", data, dirs_at + 8 * i) for i in range(ndirs)]
    sections = []
    for i in range(nsections):
        _, vsize, vaddr, rawsize, rawptr = struct.unpack_from("<8sIIII", data, opt + opt_size + 40 * i)
        sections.append((vaddr, max(vsize, rawsize), rawptr))

    def offset(rva: int) -> int:
        for vaddr, size, rawptr in sections:
            if vaddr <= rva < vaddr + size:
                return rva - vaddr + rawptr
        raise PEError(f"{path}: RVA {rva:#x} in no section")

    def cstring(rva: int) -> str:
        at = offset(rva)
        return data[at:data.index(b"\0", at)].decode("ascii")

    dll_name, exports = "", []
    if ndirs > EXPORT and dirs[EXPORT][0]:
        at = offset(dirs[EXPORT][0])
        # Name @12, Base, NumberOfFunctions, NumberOfNames @24, AddressOfFunctions, AddressOfNames @32
        name_rva, _, _, nnames, _, names_rva = struct.unpack_from("<IIIIII", data, at + 12)
        dll_name = cstring(name_rva)
        names = offset(names_rva)
        exports = [cstring(struct.unpack_from("<I", data, names + 4 * i)[0]) for i in range(nnames)]
    imports = []
    for index, size in ((IMPORT, 20), (DELAY_IMPORT, 32)):
        if ndirs <= index or not dirs[index][0]:
            continue
        at = offset(dirs[index][0])
        while True:
            entry = data[at:at + size]
            if len(entry) < size or not any(entry):
                break
            name_rva = struct.unpack_from("<I", entry, 12 if index == IMPORT else 4)[0]
            imports.append(cstring(name_rva))
            at += size
    return Image(MACHINES.get(machine, hex(machine)), bool(characteristics & 0x2000), plus,
                 dll_name, tuple(sorted(exports)), tuple(imports))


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
