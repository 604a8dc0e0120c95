"""Error of the B_D quadrature rules (FAST, MEDIUM, ACCURATE) against a finer rule.

Prints one JSON record per (D, model, r_crit): the largest |B(rule) - B(FINE)| over
E_loss/T in {0.01, 0.1, 1} (flux measure, the default convention otherwise), and the
estimate the CLI prints, |B(rule) - B(refined(rule))|.  FINE is itself not converged in
3-D (ln|sin theta| has interior zeros), so read the 3-D numbers as a lower bound.

    python benchmarks/kse_quadrature_survey.py
"""

from __future__ import annotations

import itertools
import json

import numpy as np

from wetgas.theory import kse

FINE = kse.BQuadrature(b_nodes=12, b_panels=26, b_zero=9, tau_nodes=12, tau_log_width=0.5,
                       tau_graded=20, tau_floor=1e-14, orbit_nodes=64)


def main() -> None:
    eps = np.array([0.01, 0.1, 1.0])
    for D, model, rc in itertools.product((2, 3), ("minimal", "extended", "squarewell"),
                                          (1.0, 1.1, 2.0)):
        ref = kse.kse_coefficients(D, eps, rc, model, "flux", quadrature=FINE).B
        rec = {"dim": D, "model": model, "r_crit": rc}
        for name, q in kse.QUADRATURES.items():
            b = kse.kse_coefficients(D, eps, rc, model, "flux", quadrature=q).B
            finer = kse.kse_coefficients(D, eps, rc, model, "flux",
                                         quadrature=kse.refined(q)).B
            rec[f"{name}_error"] = float(np.max(np.abs(b - ref)))
            rec[f"{name}_estimate"] = float(np.max(np.abs(b - finer)))
        print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
