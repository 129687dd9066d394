"""A C host as an engine of the matrix: tests/hosts/fmi2host.c in system mode (``--system
PLAN``, under ``env -i``) running the native FMUs from the plan ``verification.export_chost``
lowers from the SSD; its reference is our master with the same native FMUs."""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from .runs import DEFAULT_HOST, DEFAULT_NATIVE_SSP, Run, aligned, case_system, display_path

def c_host(host: Path = DEFAULT_HOST, native_ssp: Path = DEFAULT_NATIVE_SSP) -> str | None:
    """Why the C host cannot run the closed loop here (None: it can): ``host`` must be built
    with the system mode (``make c-host``) and ``native_ssp`` exist (``make native``)."""
    missing = []
    if not (Path(host).is_file() and os.access(host, os.X_OK)):
        missing.append(f"no {Path(host).name} at {display_path(host)} (`make c-host`)")
    else:
        usage = subprocess.run([str(host)], env={}, capture_output=True, text=True, timeout=60)
        if "--system" not in usage.stderr:
            missing.append(f"{display_path(host)} has no system mode (`--system`): rebuild it "
                           "(`make c-host`)")
    if not Path(native_ssp).is_file():
        missing.append(f"no {display_path(native_ssp)} (`make native`)")
    return "; ".join(missing) or None


def run_c_host(native_ssp, case: str, stop: float, step: float, host: Path = DEFAULT_HOST,
               record: list[str] | None = None) -> Run:
    """The case's plan (``verification.export_chost``; ``record``: its CSV columns, default
    ours) in ``fmi2host --system`` under an empty environment; what it applied is what the host
    read back from the FMUs after the run."""
    from verification import export_chost
    system = case_system(native_ssp, case)
    work = Path(tempfile.mkdtemp(prefix="interop_chost_"))
    try:
        plan = export_chost.export(native_ssp, case, work, stop, step, record=record)
        order = [line.split()[1] for line in plan.read_text().splitlines()
                 if line.startswith("fmu ")]
        columns, read_back, wall = export_chost.run(host, plan, work / f"{case}.csv")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    applied, typed = {}, []
    for name, comp in system.components.items():
        for pname, value in comp.parameters.items():
            text = read_back[f"{name}.{pname}"]
            held = export_chost.holds(text, value)
            if held:
                applied.setdefault(name, {})[pname] = value
            if isinstance(value, (bool, str)):
                shown = repr(text) if isinstance(value, str) else text
                typed.append(f"{name}.{pname} = {shown}" + ("" if held else
                                                              f" (the .ssv: {value!r})"))
    facts = {"what": "`fmi2host --system PLAN` (tests/hosts/fmi2host.c, `env -i`), native "
                     "FMUs; reference: our master with the native FMUs",
             "loads": "needs a conversion: the plan file (`python -m verification.interop "
                      "export c-host`)",
             "strings": ("yes: fmi2SetString / fmi2SetBoolean from the plan; read back from the "
                         "FMUs after the run: " + ", ".join(typed)),
             "order": "Gauss-Seidel by direct feedthrough, as the plan lists it: "
                      + ", ".join(order),
             "initial": "the plan's exchange after fmi2ExitInitializationMode, as ours "
                        "(Plant.u read back from the Plant before its first fmi2DoStep)"}
    plant_u0 = {k.split(".", 1)[1]: float(v[0]) for k, v in columns.items()
                if k.startswith("Plant.u.")}
    return Run(aligned(columns["time"], columns, step, lag=0, stop=stop), wall, applied,
               plant_u0, facts)
