"""SuperLU's default (COLAMD) against the symmetric mode of ``fem.model.factorize`` on full-order steps.

Usage:
    python bench/soft_fem/factorization.py [--refine 1|2] [--animations two_legs_90deg,six_legs_two_groups]
        [--steps 30]

For each animation: the step matrix of its 8th step (captured from a real run at a fixed pressure),
timed with both factorizations (fill, ms), then whole full-order steps with each factorization,
interleaved twice in this process (CPU ms per step after two untimed steps). Prints its numbers
(docs/soft_fem_results.md, session 14).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.sparse.linalg import splu  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_reduction as br  # noqa: E402
from coopt_soft_fem.fem import model as fem_model  # noqa: E402
from coopt_soft_fem.fem.mesh import LegGeometry  # noqa: E402
from coopt_soft_fem.fem.robot import crawler_scene  # noqa: E402
from coopt_soft_fem.fem.scene import SimParams  # noqa: E402

SYMMETRIC = fem_model.factorize
FACTORIZATIONS = {"default (COLAMD)": splu, "symmetric mode": SYMMETRIC}


def _model(name: str, refine: int):
    p_top = 240.0 if refine == 2 else 343.5
    design, nreg, targets = br.animations(6.0, p_top)[name]
    scene = crawler_scene(design, LegGeometry(refine=refine), SimParams())
    scene.n_regulators = nreg
    return fem_model.FullModel(scene), nreg, targets, p_top


def step_matrix(name: str, refine: int):
    """The last step matrix of 8 full-order steps of ``name`` at 100 sim kPa on its first regulator."""
    model, nreg, _, _ = _model(name, refine)
    captured = []
    fem_model.factorize = lambda a: (captured.append(a.copy()), SYMMETRIC(a))[1]
    try:
        for _ in range(8):
            model.step(np.r_[100.0, np.zeros(nreg - 1)])
    finally:
        fem_model.factorize = SYMMETRIC
    return captured[-1].tocsc()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--refine", type=int, default=1)
    ap.add_argument("--animations", default="two_legs_90deg,six_legs_two_groups")
    ap.add_argument("--steps", type=int, default=30)
    a = ap.parse_args()
    for name in a.animations.split(","):
        mat = step_matrix(name, a.refine)
        asym = abs(mat - mat.T).max() / abs(mat).max()
        print(f"{name}, refine {a.refine}: {mat.shape[0]} unknowns, relative asymmetry {asym:.1e}", flush=True)
        for label, factor in FACTORIZATIONS.items():
            c0 = time.process_time()
            for _ in range(3):
                lu = factor(mat)
            print(f"  {label}: {(time.process_time() - c0) / 3 * 1e3:.0f} ms, fill {lu.L.nnz + lu.U.nnz}", flush=True)
        cpu: dict[str, list[float]] = {label: [] for label in FACTORIZATIONS}
        for _ in range(2):
            for label, factor in FACTORIZATIONS.items():
                fem_model.factorize = factor
                try:
                    model, nreg, targets, p_top = _model(name, a.refine)
                    cpu[label].append(br._step_cpu(model, nreg, targets, a.steps * model.scene.params.dt,
                                                   rate=p_top / 343.5 * br.RATE, warmup=2) / a.steps)
                finally:
                    fem_model.factorize = SYMMETRIC
        mean = {label: float(np.mean(v)) for label, v in cpu.items()}
        print("  steps: " + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in mean.items())
              + f" -> {mean['default (COLAMD)'] / mean['symmetric mode']:.2f}x", flush=True)


if __name__ == "__main__":
    main()
