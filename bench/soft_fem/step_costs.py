"""What the pieces of one reduced step cost, and measured alternatives.

Usage:
    python bench/soft_fem/step_costs.py [--preset accurate] [--animation NAME]
    python bench/soft_fem/step_costs.py --refine 2 --p-top 240 --mode-tol 0.0001 --hyper-tol 0.001 [--animation NAME]

Steps a test animation (default the six-leg one) for 1 s on the reduction (``--preset``, default the
thesis's recipe; ``--refine`` / ``--p-top`` for the refined mesh's reductions), then times, on its legs'
current state, each piece of the elastic and pressure forces (:meth:`_Group.internal`): the element
rows both ways (precomputed products, and from edge differences, :func:`rows_from_edges`), the
tangent ``Q^T Q``, the force, the pressure product on the upper triangles of the symmetric tensor
and on the whole tensor; and, on the same rows: ``ssyrk`` for the tangent, one matrix-free product
``Q^T (Q v)`` (what a Krylov solve pays per iteration), and both implementations of the friction
terms on the current floor contact. Milliseconds, median of repeats (docs/soft_fem_results.md, "Where a
reduced step's time goes"). Needs the reduction in the cache (the refined one: ``python -m
coopt_soft_fem.build_reductions --refine 2 --p-max 240 --mode-tol 0.0001 --hyper-tol 0.001``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.linalg.blas import ssyrk  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_reduction as br  # noqa: E402
from coopt_soft_fem.fem import reduced as R  # noqa: E402
from coopt_soft_fem.fem.mesh import LegGeometry  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel  # noqa: E402
from coopt_soft_fem.fem.scene import SimParams  # noqa: E402
from coopt_soft_fem.reduction.build import load_reductions  # noqa: E402
from coopt_soft_fem.reduction.presets import get_preset  # noqa: E402
from coopt_soft_fem.reduction.snapshots import animate  # noqa: E402


def timed(fn, repeats: int = 30) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default=None)
    ap.add_argument("--refine", type=int, default=1)
    ap.add_argument("--p-top", type=float, default=343.5, help="simulated kPa of real 90 kPa")
    ap.add_argument("--mode-tol", type=float, default=0.0032)
    ap.add_argument("--hyper-tol", type=float, default=0.001)
    ap.add_argument("--animation", default="six_legs_two_groups", choices=list(br.animations(6.0)))
    args = ap.parse_args()
    geom = LegGeometry(refine=args.refine)
    leg, dsk = load_reductions(geom, args.mode_tol, args.hyper_tol, args.p_top,
                               get_preset(args.preset) if args.preset else None)
    design, nreg, targets = br.animations(6.0, args.p_top)[args.animation]
    model = animate(design, nreg, targets, 1.0, geom, SimParams(), rate=args.p_top / 343.5 * br.RATE, every=5,
                    model_cls=ReducedModel, leg_reduction=leg, disk_reduction=dsk)["model"]
    grp = model.groups[1]
    q, (G, ns, m) = model.q[grp.idx], (grp.G, grp.ns, grp.m)
    frames = grp.frames(q)
    # the same group with the other way of forming its element rows
    limits = R.EDGE_ROWS_MIN_BYTES, R.EDGE_ROWS_MAX_PARTS
    R.EDGE_ROWS_MIN_BYTES, R.EDGE_ROWS_MAX_PARTS = (float("inf"), 0) if grp.E is not None else (0, G)
    try:
        other = ReducedModel(model.scene).groups[1]
    finally:
        R.EDGE_ROWS_MIN_BYTES, R.EDGE_ROWS_MAX_PARTS = limits
    by_edges, precomputed = (grp, other) if grp.E is not None else (other, grp)
    qc = grp.element_rows(frames)
    qa = grp.q_aug.astype(grp.dtype)[:, :, None]
    v = np.ones((G, m, 1), dtype=grp.dtype)
    upper = np.triu_indices(m)
    kp1_full = np.zeros((m, m, m), dtype=grp.dtype)
    kp1_full[:, upper[0], upper[1]] = grp.kp1
    kp1_full[:, upper[1], upper[0]] = grp.kp1
    kp1_full = kp1_full.reshape(m, m * m)
    qf = q.astype(grp.dtype)
    used = "from edges" if grp.E is not None else "precomputed"
    pieces = {
        "edge frames": lambda: grp.frames(q),
        "element rows, precomputed": lambda: precomputed.element_rows(frames),
        "element rows, from edges": lambda: by_edges.element_rows(frames),
        "tangent Q^T Q": lambda: np.matmul(qc[:, :, :m].transpose(0, 2, 1), qc[:, :, :m]),
        "force -Q^T (Q q + c)": lambda: np.matmul(qc[:, :, :m].transpose(0, 2, 1), np.matmul(qc, qa)),
        "pressure K0 + q K1": lambda: R._symmetric_from_upper(grp.kp0, qf @ grp.kp1),
        "was: whole tensor": lambda: grp.kp0[None] + (qf @ kp1_full).reshape(G, m, m),
        f"internal (rows {used})": lambda: grp.internal(q, np.ones(G), True, None),
        "alt: ssyrk tangent": lambda: [ssyrk(1.0, np.asfortranarray(qc[g, :, :m]), trans=1) for g in range(G)],
        "alt: one Q^T (Q v)": lambda: np.matmul(qc[:, :, :m].transpose(0, 2, 1), np.matmul(qc[:, :, :m], v)),
    }
    ctp, h = model.scene.params.contact, model.scene.params.dt
    con = model.contact.normal(model.q, model.qd, ctp, h)
    if con is not None:  # friction terms of the floor contact now, both implementations
        rxy, fn, v0 = con[2]
        coef = h * ctp.friction * fn / np.sqrt(np.einsum("pki,pki->pk", v0, v0) + ctp.slip_velocity ** 2)
        qd = np.ascontiguousarray(model.contact.qq[:, :, 1])
        visc, zero = np.stack([coef, np.zeros_like(coef), coef], axis=2), np.zeros(rxy.shape[:2])
        pieces["friction terms, BLAS"] = lambda: R._friction_terms_blas(rxy, visc, zero, qd)
        pieces["friction terms, loops"] = lambda: R._friction_terms(rxy, visc, zero, qd)
    rows_mb = (precomputed.P.nbytes, by_edges.E.nbytes + by_edges.S_edges.nbytes)
    print(f"{args.animation}: {G} legs, {m} modes, {ns} sampled elements, rows {grp.dtype.__name__}, kept rows "
          f"{rows_mb[0] / 1e6:.1f} MB precomputed / {rows_mb[1] / 1e6:.1f} MB from edges (this model: {used}), "
          f"per-step rows {qc.nbytes / 1e6:.1f} MB, pressure tensor {grp.kp1.nbytes / 1e6:.1f} MB")
    for name, fn in pieces.items():
        print(f"  {name:26s} {timed(fn):7.3f} ms", flush=True)


if __name__ == "__main__":
    main()
