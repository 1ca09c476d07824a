"""What the pieces of one reduced 6-leg step cost, and three measured alternatives.

Usage:
    python bench/soft_fem/step_costs.py [--preset accurate]

Steps the six-leg test animation for 1 s on the reduction (``--preset``, default the thesis's recipe),
then times, on its legs' current state, each piece of the elastic and pressure forces
(:meth:`_Group.internal`) and, on the same rows: ``ssyrk`` for the tangent, the rows formed from
element edges (``T_e (6 x 9)`` times edge differences; a stand-in of the right shapes), one
matrix-free product ``Q^T (Q v)`` (what a Krylov solve pays per iteration), the pressure product in
double precision (as before session 11), and both implementations of the friction terms on the
current floor contact. Milliseconds, median of
repeats (docs/soft_fem_results.md, session 11).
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
from coopt_soft_fem.fem.mesh import LegGeometry  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel, _friction_terms, _friction_terms_blas  # noqa: E402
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
    args = ap.parse_args()
    leg, dsk = load_reductions(LegGeometry(), preset=get_preset(args.preset)) if args.preset else load_reductions()
    design, nreg, targets = br.animations(6.0)["six_legs_two_groups"]
    model = animate(design, nreg, targets, 1.0, LegGeometry(), SimParams(), rate=br.RATE, every=5,
                    model_cls=ReducedModel, leg_reduction=leg, disk_reduction=dsk)["model"]
    grp = model.groups[1]
    q, (G, ns, m) = model.q[grp.idx], (grp.G, grp.ns, grp.m)
    frames = grp.frames(q)
    rows_in = frames.reshape(G, ns, 9).transpose(1, 0, 2).astype(grp.dtype)
    qc = grp._qbuf.reshape(G, ns * 6, m + 1)
    qa = grp.q_aug.astype(grp.dtype)[:, :, None]
    v = np.ones((G, m, 1), dtype=grp.dtype)
    rng = np.random.default_rng(0)
    s2, edges = (rng.standard_normal(s).astype(grp.dtype) for s in ((ns, 6, 3, 3), (ns, 9, m + 1)))
    tbuf = np.empty((ns, G, 6, 3, 3), dtype=grp.dtype)
    kp1_double = grp.kp1.astype(float)
    frames_t = frames.astype(grp.dtype).transpose(1, 0, 3, 2)

    def edge_rows() -> None:
        np.matmul(s2.reshape(ns, 1, 18, 3), frames_t, out=tbuf.reshape(ns, G, 18, 3))
        np.matmul(tbuf.reshape(ns, G, 6, 9), edges[:, None], out=grp._qbuf.transpose(1, 0, 2, 3))

    pieces = {
        "edge frames": lambda: grp.frames(q),
        "element rows Q": lambda: np.matmul(rows_in, grp.P, out=grp._qbuf.reshape(G, ns, -1).transpose(1, 0, 2)),
        "tangent Q^T Q": lambda: np.matmul(qc[:, :, :m].transpose(0, 2, 1), qc[:, :, :m]),
        "force -Q^T (Q q + c)": lambda: np.matmul(qc[:, :, :m].transpose(0, 2, 1), np.matmul(qc, qa)),
        "pressure q K1": lambda: q.astype(grp.dtype) @ grp.kp1,
        "internal (all of it)": lambda: grp.internal(q, np.ones(G), True, None),
        "alt: ssyrk tangent": lambda: [ssyrk(1.0, np.asfortranarray(qc[g, :, :m]), trans=1) for g in range(G)],
        "alt: rows from edges": edge_rows,
        "alt: one Q^T (Q v)": lambda: np.matmul(qc[:, :, :m].transpose(0, 2, 1), np.matmul(qc[:, :, :m], v)),
        "was: pressure, double": lambda: q @ kp1_double,
    }
    ctp, h = model.scene.params.contact, model.scene.params.dt
    con = model.contact.normal(model.q, model.qd, ctp, h)
    if con is not None:  # friction terms of the floor contact now, both implementations
        rxy, fn, v0 = con[2]
        coef = h * ctp.friction * fn / np.sqrt(np.einsum("pki,pki->pk", v0, v0) + ctp.slip_velocity ** 2)
        qd = np.ascontiguousarray(model.contact.qq[:, :, 1])
        pieces["friction terms, BLAS"] = lambda: _friction_terms_blas(rxy, coef, qd)
        pieces["friction terms, loops"] = lambda: _friction_terms(rxy, coef, qd)
    print(f"{G} legs, {m} modes, {ns} sampled elements, rows {grp.dtype.__name__}, "
          f"precomputed rows {grp.P.nbytes / 1e6:.1f} MB, per-step rows {qc.nbytes / 1e6:.1f} MB")
    for name, fn in pieces.items():
        print(f"  {name:22s} {timed(fn):7.3f} ms", flush=True)


if __name__ == "__main__":
    main()
