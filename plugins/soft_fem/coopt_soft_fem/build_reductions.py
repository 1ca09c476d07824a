"""Command line: build the crawler's modular reduction (leg + disk) into the cache.

Usage: ``python -m coopt_soft_fem.build_reductions [--mode-tol 0.0032] [--hyper-tol 0.001] [--grid]
[--preset NAME] [--refine R]``. ``--grid`` builds the 3 x 3 tolerance grid from one set of snapshots
(saved alongside); ``--preset`` builds a named recipe of :mod:`coopt_soft_fem.reduction.presets`
instead (``accurate``: about 40 CPU-minutes of full-order snapshots the first time); ``--refine``
reduces a finer leg mesh (``LegGeometry.refine``; 2: 7,776 tetrahedra, whose full-order snapshots
cost about 15x the default mesh's). Snapshots are cached in the same folder
(``snapshots_default.npz``, ``snapshots_gaits_<count>.npz``, tagged ``_r<R>`` for a refined mesh and
``_p<P>`` for a ``--p-max`` other than 343.5) and reused. ``--p-max`` is the simulated pressure of real
90 kPa in the simulator's ``pressure_map``; the snapshots' slew rates scale with it.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from coopt_core.errors import CooptError
from coopt_soft_fem.fem.mesh import LegGeometry, check_pressure_top
from coopt_soft_fem.reduction.build import (
    DEFAULT_P_MAX,
    build_preset,
    build_reductions,
    cache_dir,
    collect_gait_snapshots,
    collect_snapshots,
    snapshot_rates,
    snapshot_tag,
)
from coopt_soft_fem.reduction.presets import PRESETS, get_preset


def cached(path: Path, collect: Callable[[], dict]) -> dict[str, np.ndarray]:
    """Snapshots from ``path``, or collected by ``collect()`` and saved there."""
    if path.exists():
        with np.load(path) as z:
            print(f"reusing snapshots {path}")
            return {"leg": z["leg"], "disk": z["disk"]}
    print(f"collecting full-order snapshots into {path} ...")
    snaps = collect()
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **snaps)
    return snaps


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mode-tol", type=float, default=0.0032)
    ap.add_argument("--hyper-tol", type=float, default=0.001)
    ap.add_argument("--p-max", type=float, default=DEFAULT_P_MAX, help="simulated pressure of the 'on' state (kPa)")
    ap.add_argument("--grid", action="store_true", help="also build the 3x3 grid of the thesis's figure 5.8")
    ap.add_argument("--preset", default=None, help=f"build a named recipe instead: {', '.join(PRESETS)}")
    ap.add_argument("--refine", type=int, default=1, help="leg mesh refinement (LegGeometry.refine)")
    args = ap.parse_args(argv)
    try:
        preset = None if args.preset is None else get_preset(args.preset, "--preset")
        geom = LegGeometry(refine=args.refine)
    except CooptError as err:
        print(f"build_reductions: error: {err}", file=sys.stderr)
        return 2
    if not args.p_max > 0:
        print(f"build_reductions: error: --p-max must be a positive simulated pressure (kPa); got {args.p_max!r}.",
              file=sys.stderr)
        return 2
    try:
        check_pressure_top(geom, args.p_max, f"--p-max {args.p_max:g}")
    except CooptError as err:
        print(f"build_reductions: error: {err}", file=sys.stderr)
        return 2
    tag = snapshot_tag(geom, args.p_max)
    t0 = time.time()
    snaps = cached(cache_dir() / f"snapshots_default{tag}.npz",
                   lambda: collect_snapshots(geom, args.p_max, snapshot_rates(args.p_max)[0]))
    if preset is not None:
        gaits = None
        if preset.gait_snapshots:
            gaits = cached(cache_dir() / f"snapshots_gaits_{preset.gait_snapshots}{tag}.npz",
                           lambda: collect_gait_snapshots(geom, args.p_max, preset.gait_snapshots))
        print(f"reducing with preset {preset.name}: {preset.description}")
        build_preset(preset, geom, args.p_max, snapshots=snaps, gait_snapshots=gaits)
    else:
        pairs = [(args.mode_tol, args.hyper_tol)]
        if args.grid:
            pairs += [(m, e) for m in (0.01, 0.0032, 0.001) for e in (0.01, 0.001, 0.0001)]
        for m, e in dict.fromkeys(pairs):
            print(f"reducing with mode_tol={m}, hyper_tol={e}")
            build_reductions(geom, m, e, args.p_max, snapshots=snaps)
    print(f"done in {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
