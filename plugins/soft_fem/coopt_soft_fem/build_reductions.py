"""Command line: build the crawler's modular reduction (leg + disk) into the cache.

Usage: ``python -m coopt_soft_fem.build_reductions [--mode-tol 0.0032] [--hyper-tol 0.001] [--grid]``.
``--grid`` builds the 3 x 3 tolerance grid from one set of snapshots (saved alongside).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from coopt_soft_fem.fem.mesh import LegGeometry
from coopt_soft_fem.reduction.build import build_reductions, cache_dir, collect_snapshots


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mode-tol", type=float, default=0.0032)
    ap.add_argument("--hyper-tol", type=float, default=0.001)
    ap.add_argument("--p-max", type=float, default=343.5, help="simulated pressure of the 'on' state (kPa)")
    ap.add_argument("--grid", action="store_true", help="also build the 3x3 grid of the thesis's figure 5.8")
    args = ap.parse_args(argv)
    geom = LegGeometry()
    t0 = time.time()
    snap_file = cache_dir() / "snapshots_default.npz"
    if snap_file.exists():
        with np.load(snap_file) as z:
            snaps = {"leg": z["leg"], "disk": z["disk"]}
        print(f"reusing snapshots {snap_file}")
    else:
        print("collecting full-order snapshots ...")
        snaps = collect_snapshots(geom, args.p_max, 600.0)
        snap_file.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(snap_file, **snaps)
    pairs = [(args.mode_tol, args.hyper_tol)]
    if args.grid:
        pairs += [(m, e) for m in (0.01, 0.0032, 0.001) for e in (0.01, 0.001, 0.0001)]
    for m, e in dict.fromkeys(pairs):
        print(f"reducing with mode_tol={m}, hyper_tol={e}")
        build_reductions(geom, m, e, args.p_max, snapshots=snaps)
    print(f"done in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
