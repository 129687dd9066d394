"""The win64 binaries of the native FMUs (native/cross.py, ``make native-win64``), checked on Linux.

``build/native-win64/<Model>.fmu`` is the Linux native FMU plus ``binaries/win64/<Model>.dll``,
cross-compiled with the ``ziglang`` wheel (zig's clang for x86_64-windows-gnu) from the FMU's own
``sources/``. What can be checked here without Windows:

* the DLL as a file (native/pe.py): an x86-64 DLL whose exports are exactly the 34 FMI 2.0
  co-simulation functions (the Linux .so's too), whose imports are Windows system DLLs only
  (KERNEL32 and the UCRT's api-ms-win-crt-*: the C++ runtime is linked in), built for the GUID of
  the FMU it is in;
* the two-platform FMU: fmpy's validation, both platforms listed, the Linux part unchanged;
* the DLL running: under wine (Debian's wine64, if installed), in tests/hosts/fmi2host.c
  cross-compiled for Windows with ``zig cc``, on each FMU's cross-check experiment: the result
  must meet the committed reference as the Linux build does (tests/test_c_host.py), and equal the
  Linux .so's to round-off. Wine is not Windows (its own loader and UCRT); see docs/fmus.md.

Slow (the first cross build takes minutes); skipped with the reason without ziglang or wine.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ziglang", reason="ziglang is not installed: the win64 build needs it "
                    "(pip install -e '.[cross]', or make native-win64)")

from fmpy import supported_platforms  # noqa: E402
from fmpy.util import read_csv  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from native_helpers import MODELS, native_dir, run_native_module  # noqa: E402,F401
from test_c_host import (TOL, assert_matches_reference, c_host, experiment, failure,  # noqa: E402,F401
                         max_relative_difference, run_host)

ROOT = Path(__file__).resolve().parent.parent
from native import cross, pe  # noqa: E402

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
WIN64 = ROOT / "build" / "native-win64"
WIN_HOST = ROOT / "build" / "hosts" / "fmi2host.exe"
#: win64 vs Linux .so on the same inputs, max |difference| relative to the signal's magnitude:
#: measured 3.6e-15 (Plant), the rest bit-identical or within a few ulps (docs/fmus.md); the two
#: builds share sources and flags, but not the compiler (zig's clang vs g++) nor the math library.
ROUND_OFF = 1e-12


def _entries(fmu: Path, skip: str = "binaries/win64/") -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist() if not n.startswith(skip)}


@pytest.fixture(scope="session")
def win64_dir(native_dir) -> Path:  # noqa: F811
    """build/native-win64 with the four two-platform FMUs, (re)built when the Linux FMUs in
    build/native are not the ones inside them."""
    stale = [m for m in MODELS if not (WIN64 / f"{m}.fmu").is_file()
             or _entries(WIN64 / f"{m}.fmu") != _entries(native_dir / f"{m}.fmu")]
    if stale:
        if shutil.which("cmake") is None:
            pytest.skip("cmake not found: the win64 FMUs cannot be built")
        run_native_module("cross", "--native", str(native_dir), "--out", str(WIN64))
    return WIN64


def _dll(win64_dir: Path, model: str, tmp_path: Path) -> Path:
    out = tmp_path / f"{model}.dll"
    with zipfile.ZipFile(win64_dir / f"{model}.fmu") as z:
        out.write_bytes(z.read(f"binaries/win64/{model}.dll"))
    return out


def _linux_exports(so: Path) -> list[str] | None:
    nm = shutil.which("nm")
    if nm is None:
        return None
    out = subprocess.run([nm, "-D", "--defined-only", str(so)], capture_output=True, text=True,
                         check=True).stdout
    return sorted(line.split()[-1] for line in out.splitlines() if line.strip())


# -- the DLL as a file -----------------------------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
def test_dll_exports_exactly_the_fmi_functions(win64_dir, model, tmp_path):
    image = pe.read(_dll(win64_dir, model, tmp_path))
    assert (image.machine, image.is_dll, image.pe32_plus) == ("x86-64", True, True)
    assert image.dll_name == f"{model}.dll"
    assert list(image.exports) == list(cross.fmi2_functions())
    assert len(image.exports) == 34  # FMI 2.0: 27 common + 7 co-simulation functions
    so = tmp_path / f"{model}.so"
    so.write_bytes(_entries(win64_dir / f"{model}.fmu", skip="none")[f"binaries/linux64/{model}.so"])
    linux = _linux_exports(so)
    if linux is not None:  # the Linux twin exports the same names (its version script)
        assert linux == list(image.exports)


@pytest.mark.parametrize("model", MODELS)
def test_dll_imports_only_windows_system_dlls(win64_dir, model, tmp_path):
    imports = pe.read(_dll(win64_dir, model, tmp_path)).imports
    assert "KERNEL32.dll" in imports
    assert [name for name in imports if not cross.is_system_dll(name)] == [], imports
    # no C++ runtime DLL (libstdc++-6, libc++, libgcc_s_seh-1, libwinpthread-1): linked in
    assert not any(name.lower().startswith("lib") for name in imports), imports


@pytest.mark.parametrize("model", MODELS)
def test_the_guid_is_in_the_fmus_resources_not_in_the_dll(win64_dir, model, tmp_path):
    """The DLL, like the .so, holds no robot and no variable table: it reads both (and the GUID
    it checks the host's against) from resources/native/ at fmi2Instantiate."""
    entries = _entries(win64_dir / f"{model}.fmu")
    guid = entries["modelDescription.xml"].decode().split('guid="', 1)[1].split('"', 1)[0]
    assert f"guid {guid}\n".encode() in entries["resources/native/variables.txt"]
    assert guid.encode() not in _dll(win64_dir, model, tmp_path).read_bytes()


def test_pe_reader_agrees_with_llvm_objdump(win64_dir, tmp_path):
    tool = shutil.which("llvm-objdump")
    if tool is None:
        pytest.skip("llvm-objdump not installed (Debian: apt-get install llvm): no second reader")
    dll = _dll(win64_dir, "Plant", tmp_path)
    text = subprocess.run([tool, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    imports = [line.split(":", 1)[1].strip() for line in text.splitlines() if "DLL Name:" in line]
    table = text.split("Export Table:", 1)[1].split("\n\n", 1)[0].splitlines()
    exports = sorted(line.split()[-1] for line in table if line.strip()[:1].isdigit())
    image = pe.read(dll)
    assert (list(image.imports), list(image.exports)) == (imports, exports)


def test_pe_reader_refuses_what_is_not_a_pe_image(tmp_path):
    elf = tmp_path / "x.so"
    elf.write_bytes(b"\x7fELF" + bytes(60))
    with pytest.raises(pe.PEError, match="no MZ header"):
        pe.read(elf)


# -- the two-platform FMU ----------------------------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
def test_two_platform_fmu_validates(win64_dir, model):
    fmu = win64_dir / f"{model}.fmu"
    assert validate_fmu(str(fmu)) == []
    assert {"linux64", "win64"} <= set(supported_platforms(str(fmu)))


@pytest.mark.parametrize("model", MODELS)
def test_linux_part_is_the_linux_fmu(win64_dir, native_dir, model):  # noqa: F811
    assert _entries(win64_dir / f"{model}.fmu") == _entries(native_dir / f"{model}.fmu")


def test_ssp_holds_the_two_platform_fmus(win64_dir):
    with zipfile.ZipFile(win64_dir / "SpaceRobot.ssp") as z:
        for model in MODELS:
            assert z.read(f"resources/{model}.fmu") == (win64_dir / f"{model}.fmu").read_bytes()


# -- the DLL running under wine ----------------------------------------------------------------
def _wine() -> str | None:
    for name in ("wine64", "wine"):
        if shutil.which(name):
            return shutil.which(name)
    return "/usr/lib/wine/wine64" if os.access("/usr/lib/wine/wine64", os.X_OK) else None


@pytest.fixture(scope="session")
def wine(tmp_path_factory):
    """(wine executable, environment): a fresh wine prefix, ended (wineserver -k) afterwards."""
    exe = _wine()
    if exe is None:
        pytest.skip("wine is not installed (Debian: apt-get install wine64): the DLLs are "
                    "checked as files only")
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = {"WINEPREFIX": str(prefix), "WINEDEBUG": "-all", "HOME": str(prefix),
           "PATH": "/usr/bin:/bin", "WINEDLLOVERRIDES": "mscoree,mshtml="}
    init = subprocess.run([exe, "wineboot", "--init"], env=env, capture_output=True, text=True,
                          timeout=300)
    if init.returncode != 0:
        pytest.skip(f"wine does not start here: {init.stderr.strip()[-500:]}")
    server = shutil.which("wineserver") or str(Path(exe).with_name("wineserver"))
    subprocess.run([server, "-w"], env=env, timeout=120)
    yield exe, env
    subprocess.run([server, "-k"], env=env, timeout=60)


@pytest.fixture(scope="session")
def win_host() -> Path:
    """tests/hosts/fmi2host.c cross-compiled for win64 with zig cc (build/hosts/fmi2host.exe)."""
    src = ROOT / "tests" / "hosts" / "fmi2host.c"
    if not WIN_HOST.is_file() or WIN_HOST.stat().st_mtime < src.stat().st_mtime:
        WIN_HOST.parent.mkdir(parents=True, exist_ok=True)
        tmp = WIN_HOST.with_suffix(".tmp.exe")
        proc = subprocess.run([str(cross.zig()), "cc", "-target", cross.TARGET, "-std=c11", "-O2",
                               "-Wall", "-Wextra", "-Werror", "-o", str(tmp), str(src)],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        tmp.replace(WIN_HOST)
        for extra in (tmp.with_suffix(".pdb"), tmp.with_suffix(".lib")):
            extra.unlink(missing_ok=True)
    return WIN_HOST


def _unzip(fmu: Path, dest: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    return dest


@pytest.mark.parametrize("model", MODELS)
def test_win64_fmu_under_wine_matches_reference_and_linux(win64_dir, wine, win_host, c_host,  # noqa: F811
                                                          model, tmp_path):
    exe, env = wine
    folder = _unzip(win64_dir / f"{model}.fmu", tmp_path / model)
    proc, out = run_host(win_host, folder, model, env, tmp_path, launcher=(exe,))
    assert proc.returncode == 0, failure(proc)
    assert_matches_reference(out, model)
    (tmp_path / "linux").mkdir()
    linux, linux_out = run_host(c_host, win64_dir / f"{model}.fmu", model, {}, tmp_path / "linux")
    assert linux.returncode == 0, failure(linux)
    result, reference = read_csv(str(out)), read_csv(str(linux_out))
    diff = max_relative_difference(result, reference)
    assert max(diff.values()) <= ROUND_OFF, diff
    equal = sum(int(np.sum(result[n] == reference[n])) for n in diff)
    print(f"{model}: win64 under wine vs linux64: max relative difference {max(diff.values()):.3g}, "
          f"{equal} of {len(diff) * len(reference)} values bit-identical")


def test_wine_host_reports_a_missing_dll(wine, win_host, win64_dir, tmp_path):
    # the host's exit status 2 and the loader's reason, as on Linux (dlerror)
    exe, env = wine
    folder = _unzip(win64_dir / "Trajectory.fmu", tmp_path / "Trajectory")
    (folder / "binaries" / "win64" / "Trajectory.dll").unlink()
    proc, _ = run_host(win_host, folder, "Trajectory", env, tmp_path, output=False,
                       launcher=(exe,))
    assert proc.returncode == 2, failure(proc)
    assert "cannot load" in proc.stderr and "Windows error 126" in proc.stderr, proc.stderr


def test_wine_bad_parameter_is_an_error_with_its_message(wine, win_host, win64_dir, tmp_path):
    # a C++ exception thrown and caught inside the DLL (libc++ with SEH unwinding), reported
    # through the host's logger as on Linux
    exe, env = wine
    folder = _unzip(win64_dir / "Plant.fmu", tmp_path / "Plant")
    proc, _ = run_host(win_host, folder, "Plant", env, tmp_path, "--start-value", "link1.Iyy",
                       "-0.1", "--logging-on", output=False, launcher=(exe,))
    assert proc.returncode == 4, failure(proc)
    assert "fmi2ExitInitializationMode returned fmi2Error" in proc.stderr, proc.stderr
    assert "not positive definite" in proc.stderr, proc.stderr


def test_wine_several_instances_in_turn(wine, win_host, win64_dir, tmp_path):
    exe, env = wine
    folder = _unzip(win64_dir / "Controller.fmu", tmp_path / "Controller")
    proc, out = run_host(win_host, folder, "Controller", env, tmp_path, "--instances", "3",
                         launcher=(exe,))
    assert proc.returncode == 0, failure(proc)
    assert_matches_reference(out, "Controller")  # the last of the three runs
