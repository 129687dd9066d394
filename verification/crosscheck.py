"""FMI cross-check files of each FMU alone: input, reference result and options.

    python -m verification.crosscheck [--write] [--fmu-dir build] [--build]

For each FMU ``<Model>`` (block folder ``fmus/<block>/crosscheck/``) this writes, in the layout
of the FMI cross-check (github.com/modelica/fmi-cross-check):

* ``<Model>_in.csv``  the input signal (FMUs with inputs only), one row per communication point;
* ``<Model>_ref.csv`` the reference result: time and up to about ten key outputs;
* ``<Model>_ref.opt`` ``StartTime``, ``StopTime``, ``StepSize`` (the communication step) and
  ``RelTol`` (passed to fmi2SetupExperiment; our FMUs integrate with fixed-step RK4 and ignore it).

The reference is what ``fmpy.simulate_fmu`` (fmpy 0.3.32) computes with the default start values,
the input file as read back (so the file, not the function below, defines the experiment) and
``output_interval = StepSize``. fmpy applies the inputs of t_n, calls fmi2DoStep and records the
outputs at t_n+1 before it applies the inputs of t_n+1: for the Controller (direct feedthrough)
a row t_n+1 > t0 is therefore the output computed from the inputs of t_n and the error integral
of t_n+1. A tool that sets the inputs of t_n+1 before it reads the outputs gets values that
differ by one step of input change; both pass the cross-check's tube validation
(``fmpy.util.validate_result``, tests/test_crosscheck.py).

Without ``--write`` the script recomputes everything and reports the largest difference to the
committed files (exit status 1 if any exceeds the tolerance of tests/test_crosscheck.py).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

from spacerobot import config as cfg  # noqa: E402
from spacerobot.trajectory import quintic  # noqa: E402

#: relative tolerance of a re-simulation against the reference: |y - y_ref| <= TOL * max(1,
#: max |y_ref|) per signal. Same FMU, same tool: the files round-trip floats exactly (repr), so
#: equal results are expected on the machine that wrote them; 1e-9 leaves room for another
#: libm, BLAS or pinocchio build (differences of a few ulp, amplified by at most ~1e3 over the
#: few hundred steps of these short, stable experiments).
TOL = 1e-9


@dataclass(frozen=True)
class Experiment:
    """One FMU's cross-check experiment."""

    model: str
    block: str
    stop: float
    step: float
    outputs: tuple[str, ...]
    inputs: Callable[[np.ndarray], dict[str, np.ndarray]] | None = None
    start: float = 0.0
    rel_tol: float = 1e-6
    notes: str = field(default="", compare=False)

    @property
    def folder(self) -> Path:
        return ROOT / "fmus" / self.block / "crosscheck"

    def path(self, suffix: str) -> Path:
        return self.folder / f"{self.model}_{suffix}"

    def grid(self) -> np.ndarray:
        n = int(round((self.stop - self.start) / self.step))
        return self.start + np.arange(n + 1) * self.step


def plant_inputs(t: np.ndarray) -> dict[str, np.ndarray]:
    """Smooth actuation from rest: thrust, a body torque and three joint torques (N, N m)."""
    ramp = 0.5 * (1 - np.cos(np.pi * np.minimum(t, 1.0)))  # 0 -> 1 over the first second
    out = {f"{g}.{c}": np.zeros_like(t) for g in ("u", "d") for c in cfg.CHANNELS}
    out.update({"u.force_x": 20.0 * ramp * np.cos(1.5 * t),
                "u.force_z": -10.0 * ramp,
                "u.torque_y": 2.0 * np.sin(2.0 * t),
                "u.torque_z": 3.0 * ramp * np.sin(1.2 * t),
                "u.tau1": 1.0 * np.sin(np.pi * t),
                "u.tau2": -2.0 * ramp,
                "u.tau3": 0.5 * np.sin(3.0 * t),
                "d.torque_x": 0.5 * ramp * np.sin(4.0 * t)})  # d adds to u
    return out


def controller_inputs(t: np.ndarray) -> dict[str, np.ndarray]:
    """The paper's reference (quintic from Q_START to Q_END over 20 s) and a plant state that
    starts off it by the fitted initial deviation and converges as exp(-t / 0.8 s)."""
    traj = cfg.TrajectoryConfig()
    ref = np.array([np.concatenate(quintic(tk, traj.q_start, traj.q_end, traj.t0, traj.tf))
                    for tk in t])
    q_des, qd_des, qdd_des = ref[:, :9], ref[:, 9:18], ref[:, 18:]
    from spacerobot.variants import INITIAL_DEVIATION
    decay = np.exp(-t / 0.8)[:, None]
    q = q_des + INITIAL_DEVIATION * decay
    qd = qd_des - INITIAL_DEVIATION / 0.8 * decay
    out = {}
    for group, values in (("q", q), ("qd", qd), ("q_des", q_des), ("qd_des", qd_des),
                          ("qdd_des", qdd_des)):
        out.update({f"{group}.{c}": values[:, i] for i, c in enumerate(cfg.COORDINATES)})
    return out


EXPERIMENTS = {e.model: e for e in (
    Experiment("Plant", "plant", 3.0, 0.01,
               ("q.x", "q.z", "q.theta", "q.psi", "q.th1", "q.th2", "q.th3", "qd.th1",
                "ee.x", "momentum.x", "kinetic_energy"), plant_inputs),
    Experiment("Controller", "controller", 2.0, 0.01,
               ("u.force_x", "u.force_z", "u.torque_x", "u.torque_z", "u.tau1", "u.tau2",
                "u.tau3", "s.x", "s.phi", "s.th2"), controller_inputs),
    Experiment("Trajectory", "trajectory", 25.0, 0.1,
               ("q_des.x", "q_des.phi", "q_des.th2", "q_des.th3", "qd_des.x", "qd_des.th2",
                "qdd_des.x", "qdd_des.th2")),
    Experiment("Disturbance", "disturbance", 10.0, 0.05,
               tuple(f"d.{c}" for c in cfg.CHANNELS)),
)}


def _format(value: float, digits: int | None) -> str:
    value = float(value) + 0.0  # no "-0"
    return repr(value) if digits is None else f"{value:.{digits}g}"


def csv_text(columns: dict[str, np.ndarray], digits: int | None = None) -> str:
    """Cross-check CSV: quoted header, ``time`` first, comma-separated, floats as repr (or with
    ``digits`` significant digits)."""
    names = list(columns)
    lines = [",".join(f'"{n}"' for n in names)]
    for row in zip(*(columns[n] for n in names)):
        lines.append(",".join(_format(v, digits) for v in row))
    return "\n".join(lines) + "\n"


def opt_text(exp: Experiment) -> str:
    return (f"StartTime, {exp.start!r}\nStopTime, {exp.stop!r}\nStepSize, {exp.step!r}\n"
            f"RelTol, {exp.rel_tol!r}\n")


def read_opt(path: Path) -> dict[str, float]:
    """``{"StartTime": ..., "StopTime": ..., "StepSize": ..., "RelTol": ...}`` of an .opt file."""
    out = {}
    for line in path.read_text().splitlines():
        if line.strip():
            key, value = line.split(",", 1)
            out[key.strip()] = float(value)
    return out


def input_text(exp: Experiment) -> str | None:
    """The input file's text (10 significant digits: the file defines the signal)."""
    if exp.inputs is None:
        return None
    t = exp.grid()
    return csv_text({"time": t, **exp.inputs(t)}, digits=10)


def simulate(exp: Experiment, fmu: Path | str, input_csv: Path | str | None,
             opt: dict | None = None) -> np.ndarray:
    """fmpy.simulate_fmu of one experiment as the cross-check prescribes; a structured array."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv
    opt = opt or {"StartTime": exp.start, "StopTime": exp.stop, "StepSize": exp.step,
                  "RelTol": exp.rel_tol}
    signal = None if input_csv is None else read_csv(str(input_csv))
    return simulate_fmu(str(fmu), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                        step_size=opt["StepSize"], output_interval=opt["StepSize"],
                        relative_tolerance=opt["RelTol"], input=signal,
                        output=list(exp.outputs))


def max_relative_difference(result: np.ndarray, reference: np.ndarray,
                            names=None) -> dict[str, float]:
    """Per signal: max |y - y_ref| / max(1, max |y_ref|) (time must match to 1e-12 s)."""
    if len(result) != len(reference) or not np.allclose(result["time"], reference["time"],
                                                       rtol=0, atol=1e-12):
        return {"time": float("inf")}
    names = names or [n for n in reference.dtype.names if n != "time"]
    return {n: float(np.max(np.abs(result[n] - reference[n]))
                     / max(1.0, float(np.max(np.abs(reference[n]))))) for n in names}


def fmu_paths(fmu_dir: Path, build: bool) -> dict[str, Path]:
    """The four FMUs in ``fmu_dir``, built there first if ``build`` or any is missing."""
    from fmus import build as build_fmus
    fmu_dir.mkdir(parents=True, exist_ok=True)
    paths = {m: fmu_dir / f"{m}.fmu" for m in EXPERIMENTS}
    for model, path in paths.items():
        if build or not path.is_file():
            build_fmus.build_fmu(model, fmu_dir)
    return paths


def generate(exp: Experiment, fmu: Path, folder: Path) -> dict[str, Path]:
    """Write the experiment's files into ``folder``; return them by kind."""
    from fmpy.util import read_csv
    folder.mkdir(parents=True, exist_ok=True)
    files = {"opt": folder / f"{exp.model}_ref.opt", "ref": folder / f"{exp.model}_ref.csv"}
    files["opt"].write_text(opt_text(exp))
    text = input_text(exp)
    if text is not None:
        files["in"] = folder / f"{exp.model}_in.csv"
        files["in"].write_text(text)
    result = simulate(exp, fmu, files.get("in"))
    files["ref"].write_text(csv_text({n: result[n] for n in ("time", *exp.outputs)}))
    reread = read_csv(str(files["ref"]))
    assert all(np.array_equal(reread[n], result[n]) for n in exp.outputs), "CSV round trip"
    return files


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true",
                        help="(re)write fmus/<block>/crosscheck/; default: compare only")
    parser.add_argument("--fmu-dir", type=Path, default=ROOT / "build")
    parser.add_argument("--build", action="store_true", help="rebuild the FMUs first")
    args = parser.parse_args(argv)
    paths = fmu_paths(args.fmu_dir, args.build)
    worst = 0.0
    from fmpy.util import read_csv
    for model, exp in EXPERIMENTS.items():
        if args.write:
            files = generate(exp, paths[model], exp.folder)
            print(f"{model}: wrote " + ", ".join(str(p.relative_to(ROOT)) for p in files.values()))
            continue
        with tempfile.TemporaryDirectory() as tmp:
            files = generate(exp, paths[model], Path(tmp))
            fresh_in = files["in"].read_text() if "in" in files else None
            committed_in = exp.path("in.csv").read_text() if fresh_in is not None else None
            if fresh_in != committed_in:
                print(f"{model}: the input file differs from what this script writes")
                worst = float("inf")
            diff = max_relative_difference(read_csv(str(files["ref"])),
                                           read_csv(str(exp.path("ref.csv"))))
            if exp.path("ref.opt").read_text() != files["opt"].read_text():
                print(f"{model}: the .opt file differs from what this script writes")
                worst = float("inf")
        name, value = max(diff.items(), key=lambda kv: kv[1])
        worst = max(worst, value)
        print(f"{model}: largest relative difference to the committed reference "
              f"{value:.3g} ({name})")
    if not args.write and worst > TOL:
        print(f"FAILED: above the tolerance {TOL:g}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
