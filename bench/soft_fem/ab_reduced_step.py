"""Episode-level A/B of two versions of the reduced step, interleaved in one process.

Usage:
    git show REV:plugins/soft_fem/coopt_soft_fem/fem/reduced.py > /tmp/reduced_old.py
    python bench/soft_fem/ab_reduced_step.py /tmp/reduced_old.py [EPISODES]

The 6-leg episode of ``bench_reduction.py --stage episode`` (design 1, 2, 3, 0, 1, 2, 3, 0, random
pressure commands, full ``CrawlerEnv``) is stepped by the installed ``ReducedModel`` ("new") and by
the one in the given file ("old") on the same scene, alternating episode by episode (the same seed
for both in each pair), so that a machine whose speed drifts affects both alike. Prints the CPU
seconds of each episode and the paired ratios.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_reduction import episode_env, run_episode  # noqa: E402


def main() -> None:
    spec = importlib.util.spec_from_file_location("reduced_old", sys.argv[1])
    old = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(old)
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    env = episode_env()
    models = {"new": env.model, "old": old.ReducedModel(env.model.scene)}
    for model in models.values():  # compile and warm up
        env.model = model
        run_episode(env, np.random.default_rng(0))
    cpu: dict[str, list[float]] = {"new": [], "old": []}
    for rep in range(episodes):
        for name in ("new", "old") if rep % 2 else ("old", "new"):
            env.model = models[name]
            c0 = time.process_time()
            run_episode(env, np.random.default_rng(rep))
            cpu[name].append(time.process_time() - c0)
    for name, times in cpu.items():
        print(f"{name}: {np.round(times, 2)} s CPU, median {np.median(times):.2f}")
    print(f"paired ratios old/new: {np.round(np.array(cpu['old']) / np.array(cpu['new']), 2)}; "
          f"load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
