"""The matrix: every engine run on one case, each cell computed (analysis), and the Markdown page
docs/interop.md (rendering).

How each difference is explained, by measurement: every engine reports which parameter values
it actually applied; our master is re-run with exactly those values. The difference between
that run and our master on the case is what the unapplied parameters cause; the difference
between the engine and that run is what its schedule causes, and running both again for
``short`` seconds at h and h/2 says whether it is first order in h (a one-step delay halves
with h: ratio 2).
"""
from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .c_host import c_host, run_c_host
from .cofmupy import _cofmupy, cofmupy_orders, integral_off, run_cofmupy
from .fmpy_ssp import run_fmpy
from .libcosim import run_libcosim
from .master import run_jacobi, run_master
from .runs import (COMPARED, DEFAULT_HOST, DEFAULT_NATIVE_SSP, DEFAULT_VENV, SAME,
                   EngineUnavailable, Run, case_system, difference, first_common, fmt)
from .venv import cofmupy_python

COLUMNS = ("engine", "loads the SSP", "applies parameter bindings",
           "sets String / Boolean parameters", "feedthrough order", "initial inputs",
           "wall time, {stop:g} s at h = {step:g} s", "max |Δ Plant.q| (m, rad)",
           "max |Δ Controller.u| (N, N·m)", "measured cause of the difference")




def _ratio(x: float) -> str:
    """A ratio of wall times: one decimal, two significant digits below 1."""
    return f"{x:.1f}" if x >= 0.95 else f"{x:.2g}"


class Matrix:
    """Runs the engines and computes the cells; ``rows`` holds one dict per engine."""

    def __init__(self, ssp, case: str, stop: float, step: float, short: float,
                 venv: Path = DEFAULT_VENV, log=print):
        self.ssp, self.case, self.stop, self.step, self.short = ssp, case, stop, step, short
        self.venv, self.log = Path(venv), log
        self._masters: dict = {}
        self.rows: list[dict] = []
        from spacerobot.variants import INITIAL_DEVIATION
        self.deviation = np.asarray(INITIAL_DEVIATION)

    def master(self, stop: float, step: float, applied: dict | None = None) -> Run:
        """Our master (cached by horizon, step and the applied parameters)."""
        key = (stop, step, json.dumps(applied, sort_keys=True, default=str))
        if key not in self._masters:
            run = run_master(self.ssp, self.case, stop, step, applied)
            self.log(f"  master{'' if applied is None else ' (engine parameters)'} "
                     f"{stop:g} s at h = {step:g}: {run.wall:.1f} s")
            self._masters[key] = run
        return self._masters[key]

    def add(self, name: str, engine) -> None:
        """Run ``engine(stop, step) -> Run`` at (stop, h), (short, h), (short, h/2); one row."""
        self.log(f"{name}:")
        try:
            full = engine(self.stop, self.step)
            self.log(f"  {self.stop:g} s at h = {self.step:g}: {full.wall:.1f} s")
            coarse = engine(self.short, self.step)
            fine = engine(self.short, self.step / 2)
            self.log(f"  {self.short:g} s at h and h/2: {coarse.wall:.1f} s, {fine.wall:.1f} s")
        except EngineUnavailable as exc:
            self.rows.append({"engine": name, "unavailable": str(exc)})
            self.log(f"  unavailable: {exc}")
            return
        self.rows.append(self.cells(name, full, coarse, fine))

    def cells(self, name: str, full: Run, coarse: Run, fine: Run) -> dict:
        h, ref = self.step, self.master(self.stop, self.step)
        row = {"engine": f"{name}: {full.facts.get('what', '')}", "wall": full.wall}
        row["loads"] = full.facts.get("loads", "")
        # Parameter bindings: the first common time point against our master.
        t_first, dq = first_common(full.result, ref.result, "Plant.q.", h)
        if np.max(np.abs(dq)) <= 1e-3 * np.max(np.abs(self.deviation)):
            row["bindings"] = (f"yes (Plant.q at t = {t_first:g} s = ours to "
                               f"{fmt(np.max(np.abs(dq)))})")
        else:
            off = np.max(np.abs(dq + self.deviation))
            row["bindings"] = (f"no: Plant.q − ours at t = {t_first:g} s is "
                               f"−INITIAL_DEVIATION to {fmt(off)}")
            if "bindings_read" in full.facts:
                row["bindings"] += (f" (fmpy's reader reads the {full.facts['bindings_read']} "
                                    "ParameterBindings; simulate_ssp never applies them)")
        row["strings"] = full.facts.get("strings", "")
        row["order"] = full.facts.get("order", "")
        # Initial inputs: the Plant's actuation in its first step against ours, u(t0).
        u_ref = {k.split(".", 1)[1]: ref.result[k][0] for k in ref.result
                 if k.startswith("Controller.u.")}
        u0 = full.plant_u0 if full.plant_u0 is not None else \
            {k.split(".", 1)[1]: full.result[k][0] for k in full.result
             if k.startswith("Controller.u.")}
        du0 = max(abs(u0[k] - u_ref[k]) for k in u_ref)
        row["initial"] = (f"Plant.u in the first step − ours u(t0): {fmt(du0)} "
                          f"(ours: max |u(t0)| = {max(map(abs, u_ref.values())):.3g})")
        if all(v == 0 for v in u0.values()):
            row["initial"] += ": the Plant's inputs start at 0"
        if "initial" in full.facts:
            row["initial"] += f"; {full.facts['initial']}"
        if "recording" in full.facts:
            sources = difference(full.result, ref.result, "Trajectory.", h)
            row["initial"] += (f"; {full.facts['recording']} (after shifting the labels, "
                               f"Trajectory.* = ours to {fmt(sources)})")
        row["dq"] = difference(full.result, ref.result, "Plant.q.", h)
        row["du"] = difference(full.result, ref.result, "Controller.u.", h)
        row["cause"] = self.cause(full, coarse, fine, row)
        return row

    def cause(self, full: Run, coarse: Run, fine: Run, row: dict) -> str:
        """What the unapplied parameters and what the schedule contribute, each measured."""
        h, parts = self.step, []
        if row["dq"] <= SAME and row["du"] <= SAME:
            return f"none: the same values to {fmt(max(row['dq'], row['du']))}"
        system = case_system(self.ssp, self.case)
        missing = [f"{c}.{p}" for c, comp in system.components.items() for p in comp.parameters
                   if full.applied is not None and p not in full.applied.get(c, {})]
        same_params = full.applied
        if missing:
            mine = self.master(self.stop, h, full.applied)
            ref = self.master(self.stop, h)
            pq = difference(mine.result, ref.result, "Plant.q.", h)
            pu = difference(mine.result, ref.result, "Controller.u.", h)
            what = (f"all {len(missing)} parameters" if len(missing) > 5
                    else ", ".join(missing))
            part = (f"parameters not applied ({what}): our master without them differs from "
                    f"ours by Δq {fmt(pq)}, Δu {fmt(pu)}")
            dev0 = np.abs(first_common(mine.result, ref.result, "Plant.q.", h)[1]
                          + self.deviation).max()
            if dev0 <= 1e-12:
                part += " (at t0: exactly −INITIAL_DEVIATION)"
            parts.append(part)
        else:
            same_params = None
        base = self.master(self.stop, h, same_params)
        sq = difference(full.result, base.result, "Plant.q.", h)
        su = difference(full.result, base.result, "Controller.u.", h)
        if sq <= SAME and su <= SAME:
            parts.append(f"schedule: none (= our master with the same parameters to "
                         f"{fmt(max(sq, su))})")
        else:
            c = difference(coarse.result, self.master(self.short, h, same_params).result,
                           "Plant.q.", h)
            f = difference(fine.result, self.master(self.short, h / 2, same_params).result,
                           "Plant.q.", h / 2)
            ratio = c / f if f > 0 else float("inf")
            order = "first order in h" if 1.7 <= ratio <= 2.3 else "not first order"
            parts.append(f"schedule: Δq {fmt(sq)}, Δu {fmt(su)} against our master with the "
                         f"same parameters; {order} (Δq(h)/Δq(h/2) = {ratio:.2f} over "
                         f"{self.short:g} s)")
        return "; ".join(parts)

    def add_unavailable(self, name: str, why: str) -> None:
        self.rows.append({"engine": name, "unavailable": why})

    def markdown(self, extra: list[str]) -> str:
        head = [
            "# Interop matrix: every engine we can reach, against our master",
            "",
            "Generated by `python -m verification.interop` (`make interop`); do not edit by hand.",
            "The code: `verification/interop/`, one module per engine (`master.py`, `libcosim.py`, "
            "`fmpy_ssp.py`, `cofmupy.py`, `c_host.py`) and `matrix.py`, which computes every cell "
            "and writes this page.",
            f"Case `{self.case}` of `{Path(self.ssp).name}`, {self.stop:g} s at h = "
            f"{self.step:g} s. Differences are the largest absolute difference over every "
            "coordinate (or channel) and every common communication point, against our master "
            "(`cosim.simulate`, Gauss-Seidel by feedthrough). Wall times are this run's, on a "
            "machine that may have been shared: compare them within one run only. CoFmuPy's is "
            "measured inside its venv, from the start of its coordinator to the last step; the "
            "others from the call to its return. The c-host row runs the native FMUs "
            "(build/native): its differences are against our master with the same native FMUs.",
            "",
            "| " + " | ".join(c.format(stop=self.stop, step=self.step) for c in COLUMNS) + " |",
            "|" + "---|" * len(COLUMNS),
        ]
        lines = []
        ours = self.master(self.stop, self.step).wall
        for r in self.rows:
            if "unavailable" in r:
                cells = [r["engine"]] + [r["unavailable"]] + ["—"] * (len(COLUMNS) - 2)
            else:
                wall = f"{r['wall']:.1f} s ({_ratio(r['wall'] / ours)}× ours"
                if "reference_wall" in r:
                    wall += (f"; {_ratio(r['wall'] / r['reference_wall'])}× our master with the "
                             f"native FMUs, {r['reference_wall']:.1f} s")
                if "wall_note" in r:
                    wall += f"; {r['wall_note']}"
                cells = [r["engine"], r["loads"], r["bindings"], r["strings"], r["order"],
                         r["initial"], wall + ")",
                         fmt(r["dq"]), fmt(r["du"]),
                         r["cause"]]
            lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
        return "\n".join(head + lines + [""] + extra + [""] + USAGE) + "\n"


#: Fixed prose under the matrix: how to run each engine as it was run here (no numbers).
USAGE = """## Running the SSP in each engine, as the matrix did

- **fmpy**: `fmpy.ssp.simulate_ssp` reads only `SystemStructure.ssd` and never applies its
  ParameterBindings. Pass the bindings yourself:
  `simulate_ssp(ssp, stop_time=T, step_size=h, parameter_set=verification.interop.fmpy_parameter_set(cosim.read_system_description(ssp, case)))`
  (names `Component.variable`, Booleans as Python bools). fmpy cannot set a String: run the
  call inside `verification.interop.fmpy_spies(set_strings=True)`, which lends
  `fmpy.ssp.simulation.set_value` an fmi2SetString branch for the call. Its rows labelled t
  hold the values after the step to t + h, and it starts every input at 0.
- **CoFmuPy**: `python -m verification.interop export cofmupy --variant C --out DIR` writes
  `DIR/C.json` (FMUs, connections, Real parameters and the initial inputs) for
  `cofmupy.Coordinator().start("DIR/C.json")`, and `DIR/C.api.json` with what the JSON cannot
  hold. The workaround that was run (`verification/export_cofmupy.py`, `--api`): build the
  coordinator's parts as `Coordinator.start` does, set the String and Boolean parameters with
  fmpy's `setString` / `setBoolean` on each handler's FMU after `DefaultMaster(...)` and before
  `init_simulation`, and pass our feedthrough order as `sequence_order`. CoFmuPy needs its own
  venv: `python -m verification.interop setup-cofmupy` (pip from PyPI: `cofmupy`, and `pin`
  for the Plant FMU).
- **libcosim**: `libcosimpy.CosimExecution.from_ssp_file("<variant>.ssd")` on the extracted
  SSP (`verification.libcosim_run.run_libcosim`).
- **C host** (`make c-host native`): `python -m verification.interop export c-host --ssp
  build/native/SpaceRobot.ssp --variant C --out DIR` writes `DIR/C.plan` (the FMUs in our
  feedthrough order, every parameter-set value as a typed start value, our Gauss-Seidel
  exchange as get/set lines) and the FMUs beside it; then
  `env -i build/hosts/fmi2host --system DIR/C.plan --output-file C.csv` runs them with no
  Python anywhere (the plan's format: tests/hosts/fmi2host.c, "system mode").
""".splitlines()


def build(ssp, case: str, stop: float, step: float, short: float, venv: Path,
          log=print, native_ssp: Path = DEFAULT_NATIVE_SSP,
          host: Path = DEFAULT_HOST) -> tuple[Matrix, list[str]]:
    """Run every engine; the matrix and the notes under it (each computed here). The c-host
    row runs ``native_ssp`` in ``host`` and compares it with our master on ``native_ssp``."""
    m = Matrix(ssp, case, stop, step, short, venv, log)
    notes: list[str] = []
    m.add("master", m.master)
    m.add("jacobi", lambda s, h: run_jacobi(ssp, case, s, h))
    add_libcosim(m, notes)
    add_fmpy(m)
    add_cofmupy(m, notes)
    add_c_host(m, notes, native_ssp, host)
    return m, notes


def add_libcosim(m: Matrix, notes: list[str]) -> None:
    """The libcosim row, and a note measuring it against our Jacobi run."""
    ssp, case, short, step = m.ssp, m.case, m.short, m.step
    m.add("libcosim", lambda s, h: run_libcosim(ssp, case, s, h))
    if m.rows[-1].get("cause") and "unavailable" not in m.rows[-1]:
        lc, jac = run_libcosim(ssp, case, short, step), run_jacobi(ssp, case, short, step)
        same = max(difference(lc.result, jac.result, p, step) for _, p, _ in COMPARED)
        notes.append(f"- libcosim against our Jacobi run ({short:g} s at h): largest difference "
                     f"{fmt(same)}: its difference to our master is the Jacobi schedule.")


def add_fmpy(m: Matrix) -> None:
    """The fmpy rows, plain and with the parameter set; the second's cause given our inputs
    at t0 in its first step."""
    ssp, case, short, step = m.ssp, m.case, m.short, m.step
    m.add("fmpy", lambda s, h: run_fmpy(ssp, case, s, h, with_parameter_set=False))
    m.add("fmpy+set", lambda s, h: run_fmpy(ssp, case, s, h, with_parameter_set=True))
    if "cause" in m.rows[-1]:
        fed = run_fmpy(ssp, case, short, step, with_parameter_set=True, initial_inputs=True)
        jac = run_jacobi(ssp, case, short, step)
        m.rows[-1]["cause"] += (
            f"; given our inputs at t0 in its first step (a spy on fmpy's do_step), it is our "
            f"Jacobi run to Δq {fmt(difference(fed.result, jac.result, 'Plant.q.', step))}, "
            f"Δu {fmt(difference(fed.result, jac.result, 'Controller.u.', step))} "
            f"({short:g} s): the rest is the Jacobi schedule and the inputs at 0")


def add_cofmupy(m: Matrix, notes: list[str]) -> None:
    """The two CoFmuPy rows (from the JSON, and with the API workaround) and their notes, or
    one row saying why CoFmuPy cannot run here."""
    from verification.export_cofmupy import export
    ssp, case, venv = m.ssp, m.case, m.venv
    work = Path(tempfile.mkdtemp(prefix="interop_cofmupy_"))
    try:
        python = cofmupy_python(venv)
        config = export(ssp, case, work, m.stop)
        typed = json.loads(_cofmupy(python, "probe", config))
        strings = "; ".join(f"{k} ({kind}) in the JSON: {msg}" for k, (kind, msg) in typed.items())
        order_cell, first = cofmupy_loop_order(python, config)

        def json_run(s, h):
            r = run_cofmupy(ssp, case, s, h, venv, use_api=False)
            r.facts.update(strings=strings + " — left out (start values stay)", order=order_cell
                           + f"; gauss_seidel: {r.facts['sequence']}")
            return r

        def api_run(s, h):
            r = run_cofmupy(ssp, case, s, h, venv, use_api=True)
            r.facts.update(strings="set with fmpy setString / setBoolean on each handler's FMU "
                                   "between fmi2Instantiate and fmi2SetupExperiment",
                           order=f"given through the API: {r.facts['sequence']}")
            return r

        m.add("cofmupy", json_run)
        m.add("cofmupy+api", api_run)
        if "cause" in m.rows[-1]:
            m.rows[-1]["cause"] += "; " + integral_off(ssp, case, m.short, m.step, venv)
        notes += cofmupy_notes(m, first)
    except EngineUnavailable as exc:
        m.add_unavailable("cofmupy", str(exc))
    finally:
        shutil.rmtree(work, ignore_errors=True)


def cofmupy_loop_order(python: Path, config: Path) -> tuple[str, dict[str, str]]:
    """The order cell of CoFmuPy's JSON row, and per PYTHONHASHSEED (0-7) the component its
    algebraic loop starts with: CoFmuPy orders the loop as a set iterates."""
    orders = cofmupy_orders(python, config)
    loop = {tuple(g) for o in orders.values() for g in o if len(g) > 1}
    first = {s: next(g for g in o if len(g) > 1)[0] for s, o in orders.items()}
    cell = (f"strongly connected components; the loop "
            f"{' / '.join(sorted(', '.join(g) for g in loop))} in a set's order: "
            f"Plant first for PYTHONHASHSEED in "
            f"{{{', '.join(s for s, f in first.items() if f == 'Plant')}}} of 0-7 "
            f"(this run: 0)")
    return cell, first


def cofmupy_notes(m: Matrix, first: dict[str, str]) -> list[str]:
    """What another loop order changes (a seed that puts another component first), and which
    pythonfmu CoFmuPy's venv ran the FMUs with."""
    ssp, case, short, step, venv = m.ssp, m.case, m.short, m.step, m.venv
    notes = []
    other = next((k for k, f in first.items() if f != "Plant"), None)
    if other is not None:
        alt = run_cofmupy(ssp, case, short, step, venv, use_api=False, seed=other)
        same = run_cofmupy(ssp, case, short, step, venv, use_api=False)
        base = m.master(short, step, same.applied)
        d_alt = difference(alt.result, base.result, "Plant.q.", step)
        d_same = difference(same.result, base.result, "Plant.q.", step)
        notes.append(f"- CoFmuPy from the JSON with PYTHONHASHSEED={other} (loop order "
                     f"{alt.facts['sequence']}): Δq {fmt(d_alt)} against our master with "
                     f"the same parameters over {short:g} s, Δq {fmt(d_same)} with "
                     f"PYTHONHASHSEED=0 ({same.facts['sequence']}).")
    probe = run_cofmupy(ssp, case, step * 2, step, venv, use_api=True)
    loaded = Path(probe.facts["pythonfmu"] or "?")
    bundled = "resources" in loaded.parts
    notes.append(f"- In CoFmuPy's venv the FMUs imported pythonfmu from "
                 f"`{'/'.join(loaded.parts[-3:])}`: "
                 + ("the copy bundled in the FMU, not the venv's." if bundled
                    else "the venv's own."))
    return notes


def add_c_host(m: Matrix, notes: list[str], native_ssp: Path, host: Path) -> None:
    """The c-host row of ``m`` (the native FMUs in ``host``, against our master with them)
    and its note, or the row saying what is not built."""
    missing = c_host(host, native_ssp)
    if missing:
        m.add_unavailable("c-host", "not built here: " + missing)
        return
    case, stop, step = m.case, m.stop, m.step
    native = Matrix(native_ssp, case, stop, step, m.short, m.venv, m.log)
    runs: list[Run] = []

    def engine(s, h):
        try:
            runs.append(run_c_host(native_ssp, case, s, h, host))
        except RuntimeError as exc:  # the host's own report is the row
            raise EngineUnavailable(str(exc)) from None
        return runs[-1]
    native.add("c-host", engine)
    row = native.rows[-1]
    m.rows.append(row)
    if "cause" not in row:
        return
    ref = native.master(stop, step)
    row["reference_wall"] = ref.wall
    lean = run_c_host(native_ssp, case, stop, step, host, record=["Plant.q.x"])
    row["wall_note"] = (f"recording 1 column instead of {len(runs[0].result) - 1} "
                        f"(%.17g text): {lean.wall:.1f} s")
    if row["cause"].startswith("none"):
        keys = [k for k in ref.result if k != "time"]
        same = all(np.array_equal(runs[0].result[k], ref.result[k]) for k in keys)
        row["cause"] = (f"none: bit for bit against our master with the native FMUs, in all "
                        f"{len(keys)} recorded outputs at all {len(ref.result['time'])} points: "
                        "the plan's schedule and initialization are ours" if same else
                        row["cause"] + " (to rounding, not bit for bit)")
    pyfmu = m.master(stop, step)
    notes.append(f"- The native FMUs against the pythonfmu FMUs, both in our master ({stop:g} s "
                 f"at h): Δq {fmt(difference(ref.result, pyfmu.result, 'Plant.q.', step))}, Δu "
                 f"{fmt(difference(ref.result, pyfmu.result, 'Controller.u.', step))}; our master "
                 f"with the native FMUs took {ref.wall:.1f} s.")
