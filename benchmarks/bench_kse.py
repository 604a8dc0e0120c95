"""Timing of A_D and B_D on a 100 x 100 (eps, r_crit) grid (not a test).

Run: python benchmarks/bench_kse.py   (prints the load, then seconds per grid, best of 3)

Grid: eps = E_loss / T in linspace(0, 1, 100) x r_crit in linspace(1, 2, 100), Maxwell
velocities, 'paper' measure, the default FAST quadrature.  The first call compiles (or
loads from the numba cache) the orbit kernels and is not timed.  Results are recorded in
docs/performance.md ("Theory: A_D and B_D").
"""

import os
import time

import numpy as np

from wetgas.theory import kse

CASES = [(D, model) for model in ("minimal", "extended", "squarewell") for D in (2, 3)]


def main():
    eps, rc = np.meshgrid(np.linspace(0.0, 1.0, 100), np.linspace(1.0, 2.0, 100))
    for model in ("minimal", "extended"):
        kse.kse_coefficients(2, 0.1, 1.1, model)  # warm caches and kernels
    print("load average (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    for D, model in CASES:
        best_a = best_ab = np.inf
        for _ in range(3):
            t = time.perf_counter()
            kse.leading_coefficient(D, eps, rc, model)
            best_a = min(best_a, time.perf_counter() - t)
            t = time.perf_counter()
            kse.kse_coefficients(D, eps, rc, model)
            best_ab = min(best_ab, time.perf_counter() - t)
        print(f"D={D} {model:10s} 100x100 grid: A only {best_a:.3f} s, A and B {best_ab:.3f} s")


if __name__ == "__main__":
    main()
