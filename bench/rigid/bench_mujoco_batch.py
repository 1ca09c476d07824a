"""Heterogeneous batched MuJoCo rollouts vs. mujoco.rollout, 64 copies, and gymnasium's vectorized Ant-v5.

Physics steps per second (control steps x frame skip) with random actions, 64 Ant designs; ours uses
4 physics steps of 4.125 ms per control step (Roboschool), gymnasium's Ant-v5 5 steps of 10 ms.

Usage:
    OMP_NUM_THREADS=1 python bench/rigid/bench_mujoco_batch.py [--steps 300] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from common import ant_designs, machine


def ours(designs: list, space, steps: int, workers: int | None, executor: str) -> float:
    from coopt_mujoco.simulator import MujocoSimulator
    from coopt_robot.locomotion import LocomotionTask

    sim = MujocoSimulator(workers=workers, executor=executor)
    sim.name = "mujoco"
    task = LocomotionTask()
    task.name = "locomotion"
    batch = sim.make_batch(space, designs, task, seed=0)
    rng = np.random.default_rng(0)
    n = len(designs)
    actions = rng.uniform(-1, 1, size=(steps + 20, n, batch.act_dim))
    batch.reset()
    for a in actions[:20]:  # warm up (processes, caches)
        batch.step(a)
    t, c = time.perf_counter(), time.process_time()
    for a in actions[20:]:
        batch.step(a)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    batch.close()
    work = steps * n * task.frame_skip
    return work / dt, (work / dc if executor != "process" else float("nan"))


def rollout_limit(designs: list, space, steps: int, threads: int) -> float:
    import mujoco
    from coopt_mujoco.compile import SpecCache
    from mujoco import rollout

    cache = SpecCache()
    compiled = [cache.compile(space.to_robot(d)) for d in designs]
    models = [c.model for c in compiled]
    datas = [mujoco.MjData(models[0]) for _ in range(threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.stack([_state(c, spec) for c in compiled])
    rng = np.random.default_rng(0)
    ctrl = rng.uniform(-1, 1, size=(len(models), steps, models[0].nu))
    with rollout.Rollout(nthread=threads) as r:
        r.rollout(models, datas, state, ctrl[:, :10])
        t, c = time.perf_counter(), time.process_time()
        r.rollout(models, datas, state, ctrl)
        dt, dc = time.perf_counter() - t, time.process_time() - c
    return len(models) * steps / dt, len(models) * steps / dc


def _state(c, spec) -> np.ndarray:
    import mujoco

    m, d = c.model, c.data
    mujoco.mj_resetData(m, d)
    d.qpos[c.root_qadr + 2] = c.robot.spawn_pos[2]
    mujoco.mj_forward(m, d)
    out = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, out, spec)
    return out


def gym_ant(n: int, steps: int, mode: str) -> float:
    import gymnasium as gym

    envs = gym.make_vec("Ant-v5", num_envs=n, vectorization_mode=mode)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(steps + 10, n, 8)).astype(np.float32)
    for a in actions[:10]:
        envs.step(a)
    t, c = time.perf_counter(), time.process_time()
    for a in actions[10:]:
        envs.step(a)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    envs.close()
    work = steps * n * 5  # Ant-v5 frame skip 5
    return work / dt, (work / dc if mode == "sync" else float("nan"))


def _spin(stop) -> None:
    while not stop.is_set():
        pass


def with_busy_core(designs, space, steps: int) -> dict:
    """Throughput with one extra process spinning on a core: fixed 2 threads vs. the free-core default."""
    import multiprocessing as mp

    stop = mp.Event()
    proc = mp.Process(target=_spin, args=(stop,), daemon=True)
    proc.start()
    time.sleep(1.0)
    try:
        out = {"busy_fixed_2_threads": ours(designs, space, steps, 2, "rollout"),
               "busy_free_cores_default": ours(designs, space, steps, None, "rollout")}
    finally:
        stop.set()
        proc.join()
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--skip-gym", action="store_true")
    ap.add_argument("--busy", action="store_true", help="also measure with one core kept busy")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    space, designs = ant_designs(args.n)
    res = {"machine_before": machine()}
    copies = [space.default()] * args.n
    runs = {
        "rollout_limit": lambda: rollout_limit(designs, space, args.steps * 4, args.workers),
        "rollout_limit_copies": lambda: rollout_limit(copies, space, args.steps * 4, args.workers),
        "hetero_rollout": lambda: ours(designs, space, args.steps, args.workers, "rollout"),
        "copies_rollout": lambda: ours(copies, space, args.steps, args.workers, "rollout"),
        "hetero_process": lambda: ours(designs, space, args.steps, args.workers, "process"),
        "hetero_inline": lambda: ours(designs, space, args.steps, 1, "inline"),
    }
    if not args.skip_gym:
        runs["gym_ant_v5_sync"] = lambda: gym_ant(args.n, args.steps // 2, "sync")
        runs["gym_ant_v5_async"] = lambda: gym_ant(args.n, args.steps // 4, "async")
    # round-robin repeats; the best of each is its least-disturbed sample on a shared machine
    samples: dict[str, list[float]] = {k: [] for k in runs}
    cpu: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(args.repeats):
        for k, fn in runs.items():
            wall, per_cpu = fn()
            samples[k].append(wall)
            cpu[k].append(per_cpu)
    for k, v in samples.items():
        res[k] = max(v)
    res["samples"] = {k: [round(x) for x in v] for k, v in samples.items()}
    # physics steps per CPU-second of this process (threads included): robust to other jobs' load;
    # not defined for multi-process runs
    res["per_cpu_second"] = {k: max(v) for k, v in cpu.items() if not np.isnan(max(v))}
    pc = res["per_cpu_second"]
    res["cpu_ratio_hetero_vs_rollout"] = pc["hetero_rollout"] / pc["rollout_limit"]
    res["cpu_ratio_hetero_vs_copies"] = pc["hetero_rollout"] / pc["copies_rollout"]
    if args.busy:
        res.update(with_busy_core(designs, space, args.steps))
    res["ratio_hetero_vs_rollout"] = res["hetero_rollout"] / res["rollout_limit"]
    res["ratio_hetero_vs_copies"] = res["hetero_rollout"] / res["copies_rollout"]
    res["ratio_copies_vs_their_limit"] = res["copies_rollout"] / res["rollout_limit_copies"]
    env_rates = {k: v / (5 if k.startswith("gym") else 4) for k, v in res.items()
                 if isinstance(v, float) and not k.startswith(("ratio", "cpu_ratio"))}
    res["env_steps_per_s"] = env_rates
    res["machine_after"] = machine()
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
