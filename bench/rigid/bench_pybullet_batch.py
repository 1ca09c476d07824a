"""PyBullet heterogeneous rollout vs. its own raw stepSimulation limit (same worlds, same cores).

Usage:
    OMP_NUM_THREADS=1 python bench/rigid/bench_pybullet_batch.py [--steps 200] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np
from common import ant_designs, machine


def ours(designs, space, steps: int, workers: int, executor: str) -> float:
    from coopt_pybullet.simulator import PybulletSimulator
    from coopt_robot.locomotion import LocomotionTask

    sim = PybulletSimulator(workers=workers, executor=executor)
    sim.name = "pybullet"
    task = LocomotionTask()
    task.name = "locomotion"
    batch = sim.make_batch(space, designs, task, seed=0)
    n = len(designs)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps + 10, n, batch.act_dim))
    batch.reset()
    for a in actions[:10]:
        batch.step(a)
    t, c = time.perf_counter(), time.process_time()
    for a in actions[10:]:
        batch.step(a)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    batch.close()
    work = steps * n * task.frame_skip
    return (work / dt, work / dc) if executor == "inline" else (work / dt, float("nan"))


def _raw_worker(args) -> float:
    designs, steps = args
    import pybullet as p
    from coopt_pybullet.shard import PybulletShard
    from coopt_roboschool.spaces import AntSpace
    from coopt_robot.locomotion import LocomotionTask

    space = AntSpace()
    task = LocomotionTask()
    shard = PybulletShard()
    robots = [space.to_robot(d) for d in designs]
    shard.build(robots, task.terrain_obj, task)
    for i, r in enumerate(robots):
        shard.set_state(i, np.asarray(r.spawn_pos), np.zeros(r.num_actuators))
    rng = np.random.default_rng(0)
    for b in shard.built:  # a constant random torque per robot: no Python work per step
        p.setJointMotorControlArray(b.body, b.joints, p.TORQUE_CONTROL,
                                    forces=(b.gear * rng.uniform(-1, 1, len(b.joints))).tolist(),
                                    physicsClientId=shard.client)
    for _ in range(10):
        p.stepSimulation(physicsClientId=shard.client)
    t, c = time.perf_counter(), time.process_time()
    for _ in range(steps):
        p.stepSimulation(physicsClientId=shard.client)
    return time.perf_counter() - t, time.process_time() - c


def raw_limit(designs, steps: int, workers: int) -> float:
    """Each worker process steps a world holding its share of the robots, with nothing else to do."""
    parts = np.array_split(np.arange(len(designs)), workers)
    with mp.get_context("fork").Pool(workers) as pool:
        times = pool.map(_raw_worker, [([designs[i] for i in idx], steps) for idx in parts])
    return len(designs) * steps * 4 / max(t[0] for t in times)


def raw_limit_cpu(designs, steps: int) -> float:
    """Physics steps per CPU-second of one process stepping all robots (robust to other jobs)."""
    _, cpu = _raw_worker((designs, steps))
    return len(designs) * steps * 4 / cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    space, designs = ant_designs(args.n)
    res = {"machine_before": machine()}
    samples: dict[str, list[float]] = {"raw_2proc": [], "process": [], "raw_cpu": [], "inline_cpu": []}
    for _ in range(args.repeats):  # round-robin; best of each = least-disturbed sample
        samples["raw_2proc"].append(raw_limit(designs, args.steps, args.workers))
        samples["process"].append(ours(designs, space, args.steps, args.workers, "process")[0])
        samples["raw_cpu"].append(raw_limit_cpu(designs, args.steps))
        samples["inline_cpu"].append(ours(designs, space, args.steps, 1, "inline")[1])
    res["raw_stepSimulation_limit_wall"] = max(samples["raw_2proc"])
    res["hetero_process_wall"] = max(samples["process"])
    res["raw_stepSimulation_per_cpu_second"] = max(samples["raw_cpu"])
    res["hetero_inline_per_cpu_second"] = max(samples["inline_cpu"])
    res["samples"] = {k: [round(x) for x in v] for k, v in samples.items()}
    res["ratio_process_vs_raw_wall"] = res["hetero_process_wall"] / res["raw_stepSimulation_limit_wall"]
    res["cpu_ratio_inline_vs_raw"] = res["hetero_inline_per_cpu_second"] / res["raw_stepSimulation_per_cpu_second"]
    res["machine_after"] = machine()
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
