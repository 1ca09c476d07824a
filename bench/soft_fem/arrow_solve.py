"""The step's arrow solve (legs tied to the disk) at the sizes of the shipped reductions: the compiled
Cholesky elimination against batched LAPACK, on synthetic symmetric positive definite blocks.

Usage:
    python bench/soft_fem/arrow_solve.py [--repeats 300]

Prints the median milliseconds of a call of each, one core (docs/soft_fem_results.md, session 16).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from coopt_soft_fem.fem.reduced import _arrow_solve, _arrow_solve_lapack  # noqa: E402
from coopt_soft_fem.threads import one_blas_thread  # noqa: E402

# (legs, leg modes, disk modes): the default reduction, sizes between, the refined one, the accurate preset
SIZES = ((6, 36, 19), (6, 48, 19), (6, 96, 19), (2, 162, 55), (6, 139, 55))
TIE_RANK = 12  # coupling columns per leg (4 tie nodes x 3)


def median_ms(fn, args: tuple, repeats: int) -> float:
    fn(*args)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t)
    return float(np.median(times)) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=300)
    a = ap.parse_args()
    one_blas_thread()
    rng = np.random.default_rng(0)
    for G, m, md in SIZES:
        x = rng.normal(size=(G, m, m))
        lblk = np.matmul(x, x.transpose(0, 2, 1)) + m * np.eye(m)
        u, vt = 0.01 * rng.normal(size=(G, m, TIE_RANK)), rng.normal(size=(G, TIE_RANK, md))
        args = (1e3 * np.eye(md), lblk, rng.normal(size=md), rng.normal(size=(G, m)),
                np.ascontiguousarray(np.matmul(u, vt).transpose(0, 2, 1)), u, vt)
        chol, lapack = median_ms(_arrow_solve, args, a.repeats), median_ms(_arrow_solve_lapack, args, a.repeats)
        print(f"{G} legs x {m} modes, disk {md}: compiled Cholesky {chol:.3f} ms, batched LAPACK {lapack:.3f} ms",
              flush=True)


if __name__ == "__main__":
    main()
