"""Timing of A_D and B_D on a 100 x 100 (eps, r_crit) grid (not a test).

Run: python benchmarks/bench_kse.py   (prints seconds per grid, best of 3)
"""

import time

import numpy as np

from wetgas.theory import kse


def main():
    eps, rc = np.meshgrid(np.linspace(0.0, 1.0, 100), np.linspace(1.0, 2.0, 100))
    kse.kse_coefficients(2, 0.1, 1.1)  # warm caches
    for D, model in [(2, "minimal"), (3, "minimal"), (2, "extended")]:
        best_a = best_ab = np.inf
        for _ in range(3):
            t = time.perf_counter()
            kse.leading_coefficient(D, eps, rc, model)
            best_a = min(best_a, time.perf_counter() - t)
            t = time.perf_counter()
            kse.kse_coefficients(D, eps, rc, model)
            best_ab = min(best_ab, time.perf_counter() - t)
        print(f"D={D} {model:9s} 100x100 grid: A only {best_a:.3f} s, A and B {best_ab:.3f} s")


if __name__ == "__main__":
    main()
