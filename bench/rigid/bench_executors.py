"""Env-steps/s of one batch of different designs under each executor, side by side in one process.

64 random Ant designs (by default) on MuJoCo, random actions, the same shards for every executor;
prints one JSON line per executor (the median of ``--repeats`` rounds, taken in turns) and the ratio
of each to ``process``, plus the bytes one step sends and receives per shard. ``ray:direct`` sends
the steps over a direct connection to each actor (the default ``ray.channel``), ``ray:actor`` as Ray
actor calls. Ray must stay on loopback on a machine without a cluster: run it in a private network
namespace, e.g.::

    unshare -n bash -c 'ip link set lo up; .venv/bin/python bench/rigid/bench_executors.py'
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine  # noqa: E402

from coopt_core.registry import get_registry  # noqa: E402


def measure(name: str, designs: list, space, task, workers: int, steps: int, warmup: int) -> dict:
    executor, _, channel = name.partition(":")
    if executor == "ray":
        import coopt_core.ray_executor as rx

        rx.configure(channel=channel or "auto")
    sim = get_registry().create("sim", "mujoco", {"executor": executor, "workers": workers})
    t0 = time.perf_counter()
    batch = sim.make_batch(space, designs, task, seed=0)
    start_s = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (warmup + steps, len(designs), batch.act_dim))
    batch.reset()
    for a in actions[:warmup]:
        batch.step(a)
    t0 = time.perf_counter()
    for a in actions[warmup:]:
        batch.step(a)
    wall = time.perf_counter() - t0
    batch.close()
    return {"executor": name, "designs": len(designs), "shards": workers, "steps": steps,
            "env_steps_per_s": round(len(designs) * steps / wall, 1), "start_s": round(start_s, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--designs", type=int, default=64)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=3, help="rounds of every executor; the median is reported")
    parser.add_argument("--executors", default="process,ray:direct,ray:actor",
                        help="comma-separated; ray:direct and ray:actor pick ray.channel")
    args = parser.parse_args()
    reg = get_registry()
    space = reg.create("space", "ant")
    task = reg.create("task", "locomotion", {"max_steps": 1000})
    designs = space.sample(args.designs, np.random.default_rng(0))
    names = args.executors.split(",")
    # the executors take turns, so that a change in the machine's load reaches all of them alike
    rounds = [[measure(e, designs, space, task, args.workers, args.steps, args.warmup) for e in names]
              for _ in range(args.repeats)]
    rows = []
    for i in range(len(names)):
        rates = [r[i]["env_steps_per_s"] for r in rounds]
        rows.append({**rounds[0][i], "env_steps_per_s": float(np.median(rates)), "rounds": rates,
                     "start_s": float(np.median([r[i]["start_s"] for r in rounds]))})
    base = next((r["env_steps_per_s"] for r in rows if r["executor"] == "process"), None)
    per_shard = args.designs // args.workers
    sample = get_registry().create("sim", "mujoco", {"executor": "inline", "workers": 1}).make_batch(
        space, designs[:per_shard], task, seed=0)
    sample.reset()
    act = np.zeros((per_shard, sample.act_dim))
    worker = sample.executor.workers[0]  # type: ignore[attr-defined]
    sent, received = len(pickle.dumps((act,), protocol=5)), len(pickle.dumps(worker.step(act), protocol=5))
    sample.close()
    for r in rows:
        r["vs_process"] = None if base is None else round(r["env_steps_per_s"] / base, 3)
        r["bytes_per_step_per_shard"] = {"sent": sent, "received": received}
        r["machine"] = machine()
        print(json.dumps(r))


if __name__ == "__main__":
    main()
