"""Fit the unstated initial deviation to the FSMC-nominal row of Table 4 (and only that row).

    python -m study.fit [--stop 30] [--step 1e-3] [--jobs N]

Why it works: with the exact model, no disturbance and the fuzzy map in its linear range
(|s| <= 5), every coordinate's error obeys the same linear ODE

    z' = e,   e' = s - Kp e - Ki z,   s' = -(Ks + G) s,    z(0) = 0, e(0) = e0, s(0) = Kp e0

(qd(0) = qd_des(0) = 0), so e_i(t) = e0_i g(t) and ITAE_i = K(T) |e0_i| with the same K for all
nine coordinates, whatever the trajectory. The deviation is then dev_i = Table4_i / K_i, sign
free. This script measures K_i with the monolithic loop (bit-identical to the FMUs), checks the
proportionality (K at 0.5x, 1x, 2x the fitted deviation, cross-coupling), computes the
continuous-time K of the ODE above for comparison, and prints the sensitivity of the five
predicted rows to the sign of the deviation. It prints Markdown; the fitted vector is pasted into
``spacerobot.variants.INITIAL_DEVIATION`` (docs/reproduction.md, "Initial deviation").
"""
from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from spacerobot.config import COORDINATES
from spacerobot.control import Gains
from spacerobot.simulation import simulate

from . import paper
from spacerobot.variants import closed_loop
from .measures import itae

#: Significant digits of the fitted deviation pasted into spacerobot.variants.
DIGITS = 4


def case_itae(case: str, deviation, stop: float, step: float) -> np.ndarray:
    """ITAE per coordinate of one case, monolithic loop."""
    r = simulate(closed_loop(case, deviation), stop=stop, step=step)
    return itae(r["time"], r["q_des"] - r["q"])


def _job(args):
    return case_itae(*args)


def continuous_k(stop: float, gains: Gains = Gains(), dt: float = 1e-4) -> float:
    """K(T) = int_0^T t |g(t)| dt of the ideal continuous-time error ODE (module docstring)."""
    kp, ki, a = gains.kp[0], gains.ki[0], gains.ks[0] + gains.g[0]
    A = np.array([[0.0, 1.0, 0.0], [-ki, -kp, 1.0], [0.0, 0.0, -a]])
    n = int(round(stop / dt))
    lam, vec = np.linalg.eig(A)  # distinct real eigenvalues for the paper's gains
    step = np.real(vec @ np.diag(np.exp(lam * dt)) @ np.linalg.inv(vec))
    x = np.array([0.0, 1.0, kp])
    g = np.empty(n + 1)
    for k in range(n + 1):
        g[k] = x[1]
        x = step @ x
    t = dt * np.arange(n + 1)
    return float(itae(t, g))


def fit(stop: float, step: float, pool: ProcessPoolExecutor, iterations: int = 3):
    """Fitted deviation (positive), the per-coordinate K_i of the final iterate, history."""
    target = paper.table4("fsmc-nominal")
    dev = target / 2.0  # K is about 2 s^2: a start close to the answer
    history = []
    for _ in range(iterations):
        got = pool.submit(case_itae, "fsmc-nominal", dev, stop, step).result()
        k = got / dev
        history.append((dev.copy(), got / target))
        dev = target / k
    return dev, k, history


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=30.0, help="horizon of the ITAE [s]")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    parser.add_argument("--jobs", type=int, default=os.cpu_count())
    args = parser.parse_args(argv)
    p = print
    with ProcessPoolExecutor(args.jobs) as pool:
        dev, k, history = fit(args.stop, args.step, pool)
        rounded = np.array([float(f"{v:.{DIGITS}g}") for v in dev])
        checks = {f: pool.submit(case_itae, "fsmc-nominal", f * rounded, args.stop, args.step)
                  for f in (0.5, 1.0, 2.0)}
        single = pool.submit(case_itae, "fsmc-nominal", np.eye(9)[0] * rounded[0],
                             args.stop, args.step)
        zero = pool.submit(case_itae, "fsmc-nominal", np.zeros(9), args.stop, args.step)
        predicted = [c for c in paper.PAPER_VARIANTS if c != "fsmc-nominal"]
        signs = {(c, sgn): pool.submit(case_itae, c, sgn * rounded, args.stop, args.step)
                 for c in predicted for sgn in (1.0, -1.0)}
        kc = continuous_k(args.stop)
        head = "| | " + " | ".join(COORDINATES) + " |\n|---|" + "---|" * 9
        row = lambda name, v, fmt="{:.4g}": (  # noqa: E731
            f"| {name} | " + " | ".join(fmt.format(x) for x in v) + " |")
        p(f"## Fit of the initial deviation (horizon {args.stop:g} s, step {args.step:g} s)\n")
        p(head)
        for i, (d, ratio) in enumerate(history):
            p(row(f"iterate {i}: ours/paper", ratio))
        p(row("K_i = ITAE_i / dev_i [s^2]", k, "{:.5f}"))
        p(row("fitted dev (m, rad)", dev, "{:.6g}"))
        p(row(f"rounded, {DIGITS} digits", rounded))
        p(row("rounded [mm or deg]", np.where(np.arange(9) < 3, 1e3, 180 / np.pi) * rounded))
        p(f"\nContinuous-time K({args.stop:g} s) of the ideal error ODE: {kc:.5f} s^2 "
          f"(the sampled loop's K differs by the zero-order hold and the Euler integral).\n")
        p("## Proportionality check: K_i at multiples of the fitted deviation\n")
        p(head)
        for f, fut in checks.items():
            p(row(f"{f:g} x dev: ITAE/(f dev) [s^2]", fut.result() / (f * rounded), "{:.5f}"))
        p(row("ITAE with dev = 0 (baseline)", zero.result(), "{:.2e}"))
        x_only = single.result()
        p(row("dev on x only: ITAE_i / ITAE_x", x_only / x_only[0], "{:.1e}"))
        p("\n## Sign sensitivity of the predicted rows (ITAE with +dev, with -dev)\n")
        p(head)
        for c in predicted:
            p(row(f"{c} +dev", signs[(c, 1.0)].result()))
            p(row(f"{c} -dev", signs[(c, -1.0)].result()))
        p("\nPaste into spacerobot/variants.py, fmus/system.py:\n")
        p("INITIAL_DEVIATION = np.array([" + ", ".join(f"{v:.{DIGITS}g}" for v in rounded) + "])")
    return 0


if __name__ == "__main__":
    sys.exit(main())
