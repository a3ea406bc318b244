"""Allocator QP time per solve (Clarabel, OSQP, the exact NNLS path) against a bare
``scipy.optimize.nnls`` call, and how far each one's ``Lambda`` is from the NNLS path's
(the programs' solutions are refined to the exact optimum: 0 expected).

    python benchmarks/bench_allocator.py [--solves 2000]

Random desired wrenches on the paper_bspline_3 optimal contacts; the QP is built once
and updated in place (``AllocationQP.solve``), exactly as in the closed loop.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.optimize import nnls

from drake_push.model.friction_cone import friction_cone_matrix
from drake_push.model.grasp import grasp_matrix
from drake_push.model.shapes import Ellipse
from drake_push.systems.allocator import AllocationQP


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solves", type=int, default=2000)
    args = parser.parse_args()
    theta = np.array([5.2705, 4.359, 3.1849])
    A = grasp_matrix(Ellipse(0.25, 0.10).contact(theta, 0.05)) @ friction_cone_matrix(0.2, 3)
    rho = 1e-6
    rng = np.random.default_rng(0)
    wrenches = rng.normal(size=(args.solves, 3)) * [1.0, 1.0, 0.2]
    stacked = np.vstack([A, np.sqrt(rho) * np.eye(6)])
    results = {}
    exact = AllocationQP(A, rho, "nnls")
    for solver in ("clarabel", "osqp", "nnls"):
        qp = AllocationQP(A, rho, solver)
        times, worst, apart = [], 0.0, 0.0
        for F in wrenches:
            t0 = time.perf_counter()
            lam, ok, status = qp.solve(F)
            times.append(time.perf_counter() - t0)
            assert ok, status
            ref, _ = nnls(stacked, np.concatenate([F, np.zeros(6)]))
            worst = max(worst, abs(np.linalg.norm(F - A @ lam) - np.linalg.norm(F - A @ ref)))
            apart = max(apart, float(np.abs(lam - exact.solve(F)[0]).max()))
        results[solver] = statistics.median(times)
        one, more = qp.refinements
        refined = "" if qp.solver is None else f"; refined in one solve {one}, in more {more}"
        print(
            f"{solver}: median {results[solver] * 1e6:.0f} us per solve, "
            f"p90 {np.percentile(times, 90) * 1e6:.0f} us; max |residual - nnls residual| "
            f"{worst:.1e}, max |Lambda - the nnls path's| {apart:.1e}{refined}"
        )
    times = []
    for F in wrenches:
        t0 = time.perf_counter()
        nnls(stacked, np.concatenate([F, np.zeros(6)]))
        times.append(time.perf_counter() - t0)
    ref = statistics.median(times)
    print(f"scipy nnls: median {ref * 1e6:.0f} us per solve")
    for solver, t in results.items():
        print(f"ratio {solver} / nnls = {t / ref:.1f}")


if __name__ == "__main__":
    main()
