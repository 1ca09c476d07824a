"""A/B of two versions of the reduced step, interleaved in one process.

Usage:
    git show REV:plugins/soft_fem/coopt_soft_fem/fem/reduced.py > /tmp/reduced_old.py
    python bench/soft_fem/ab_reduced_step.py /tmp/reduced_old.py [EPISODES]
    python bench/soft_fem/ab_reduced_step.py /tmp/reduced_old.py --animations [--preset accurate] [--rounds 2]
        [--refine 2 --p-top 240 --mode-tol 0.0001 --hyper-tol 0.001] [--only NAME]

Episodes (default): the 6-leg episode of ``bench_reduction.py --stage episode`` (design 1, 2, 3, 0, 1,
2, 3, 0, random pressure commands, full ``CrawlerEnv``) is stepped by the installed ``ReducedModel``
("new") and by the one in the given file ("old") on the same scene, alternating episode by episode
(the same seed for both in each pair), so that a machine whose speed drifts affects both alike.
Prints the CPU seconds of each episode and the paired ratios.

``--animations``: the four 6-s test animations on a reduction (``--preset``, default the thesis's
recipe), old and new alternating round by round; prints each round's CPU seconds and node errors
against the cached full-order runs (``bench_reduction.py --stage full``; with ``--refine`` / ``--p-top``
those of ``refined_mesh.py --stage full``, "n/a" where none is cached).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_reduction as br  # noqa: E402
from coopt_soft_fem.fem.mesh import LegGeometry  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel  # noqa: E402
from coopt_soft_fem.fem.scene import SimParams  # noqa: E402
from coopt_soft_fem.reduction.build import load_reductions  # noqa: E402
from coopt_soft_fem.reduction.presets import get_preset  # noqa: E402
from coopt_soft_fem.reduction.snapshots import animate  # noqa: E402


def episodes(old, count: int) -> None:
    env = br.episode_env()
    models = {"new": env.model, "old": old.ReducedModel(env.model.scene)}
    for model in models.values():  # compile and warm up
        env.model = model
        br.run_episode(env, np.random.default_rng(0))
    cpu: dict[str, list[float]] = {"new": [], "old": []}
    for rep in range(count):
        for name in ("new", "old") if rep % 2 else ("old", "new"):
            env.model = models[name]
            c0 = time.process_time()
            br.run_episode(env, np.random.default_rng(rep))
            cpu[name].append(time.process_time() - c0)
    for name, times in cpu.items():
        print(f"{name}: {np.round(times, 2)} s CPU, median {np.median(times):.2f}")
    print(f"paired ratios old/new: {np.round(np.array(cpu['old']) / np.array(cpu['new']), 2)}; "
          f"load {os.getloadavg()[0]:.2f}")


def animations(old, preset: str | None, rounds: int, refine: int = 1, p_top: float = 343.5,
               tolerances: tuple[float, float] = (0.0032, 0.001), only: str | None = None) -> None:
    geom = LegGeometry(refine=refine)
    leg, dsk = load_reductions(geom, *tolerances, p_top, get_preset(preset) if preset else None)
    if refine == 1 and p_top == 343.5:
        full = br.run_full(6.0)
    else:  # the refined mesh's full-order runs (bench/soft_fem/refined_mesh.py --stage full)
        import refined_mesh

        full = {}
        for anim in br.animations(6.0):
            path = refined_mesh._full_path(anim, 6.0, p_top)
            if path.exists():  # else times only (a refined full run is 10-40 CPU-min)
                with np.load(path) as z:
                    full[anim] = {"positions": z["positions"], "centre": z["centre"]}
    for rnd in range(rounds):
        for name, cls in (("old", old.ReducedModel), ("new", ReducedModel))[:: 1 if rnd % 2 == 0 else -1]:
            errors, cpu = [], 0.0
            for anim, (design, nreg, targets) in br.animations(6.0, p_top).items():
                if only and anim != only:
                    continue
                c0 = time.process_time()
                res = animate(design, nreg, targets, 6.0, geom, SimParams(), rate=p_top / 343.5 * br.RATE, every=5,
                              model_cls=cls, leg_reduction=leg, disk_reduction=dsk)
                cpu += time.process_time() - c0
                errors.append(f"{br.metrics(full[anim], res)['rel_rms'] * 100:.4f}%" if anim in full else "n/a")
            print(f"round {rnd} {name}: {cpu:.1f} s CPU, node errors " + " / ".join(errors)
                  + f"; load {os.getloadavg()[0]:.2f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("old_reduced_py")
    ap.add_argument("episodes", nargs="?", type=int, default=5)
    ap.add_argument("--animations", action="store_true", help="time the four test animations instead")
    ap.add_argument("--preset", default=None, help="--animations: reduction preset (default: the thesis's recipe)")
    ap.add_argument("--rounds", type=int, default=2, help="--animations: old/new rounds")
    ap.add_argument("--refine", type=int, default=1, help="--animations: the leg mesh's refinement")
    ap.add_argument("--p-top", type=float, default=343.5, help="--animations: simulated kPa of real 90 kPa")
    ap.add_argument("--mode-tol", type=float, default=0.0032, help="--animations: POD tolerance")
    ap.add_argument("--hyper-tol", type=float, default=0.001, help="--animations: ECSW tolerance")
    ap.add_argument("--only", default=None, help="--animations: one animation")
    args = ap.parse_args()
    # a fresh copy: numba cannot reload the kernels it cached for a module loaded from a file path
    copy = Path(tempfile.mkdtemp()) / "reduced_old.py"
    shutil.copy(args.old_reduced_py, copy)
    spec = importlib.util.spec_from_file_location("reduced_old", copy)
    old = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(old)
    if args.animations:
        animations(old, args.preset, args.rounds, args.refine, args.p_top, (args.mode_tol, args.hyper_tol),
                   args.only)
    else:
        episodes(old, args.episodes)


if __name__ == "__main__":
    main()
