"""Env steps/s of ``mjwarp`` (MuJoCo Warp) and ``mujoco`` on the same N different designs, random actions.

For each robot (Hopper, Ant), N designs are drawn from the space (seed 0) and stepped on the level
locomotion task with uniform random actions in [-1, 1]:

- ``mjwarp batch``: the simulator's batch as a trainer sees it (numpy actions in, numpy
  observations, rewards and episodes out, auto-reset);
- ``mjwarp device``: the device loop alone (actions drawn on the device, task math on the device,
  finished robots reset on the device): what a learner on the same device would see;
- ``mujoco batch``: the ``mujoco`` simulator's batch (``rollout`` executor, threads = free cores).

The first ``--warmup`` control steps (kernel compilation or loading, CUDA graph capture) are not
timed. One env step is one control step of one design (``frame_skip`` = 4 physics steps).

    OMP_NUM_THREADS=1 python bench/gpu/bench_mjwarp.py --device cpu --designs 64 --steps 50
    python bench/gpu/bench_mjwarp.py --device cuda --designs 4096 --robots hopper
    python bench/gpu/bench_mjwarp.py --device cuda --designs 1024 --robots ant
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import datetime, timezone

import numpy as np
import torch
from coopt_mjwarp.simulator import MjwarpSimulator
from coopt_mujoco.simulator import MujocoSimulator
from coopt_roboschool.spaces import AntSpace, HopperSpace
from coopt_robot.locomotion import LocomotionTask

SPACES = {"hopper": HopperSpace, "ant": AntSpace}


def batch_rate(sim, space, designs, task, steps: int, warmup: int) -> float:
    """Env steps/s of ``sim``'s batch of ``designs`` over ``steps`` control steps after ``warmup``."""
    batch = sim.make_batch(space, designs, task, seed=0)
    rng = np.random.default_rng(0)
    batch.reset()
    shape = (batch.num_envs, batch.act_dim)
    for _ in range(warmup):
        batch.step(rng.uniform(-1, 1, shape))
    t = time.perf_counter()
    for _ in range(steps):
        batch.step(rng.uniform(-1, 1, shape))
    rate = steps * batch.num_envs / (time.perf_counter() - t)
    batch.close()
    return rate


def device_rate(sim: MjwarpSimulator, space, designs, task, steps: int, warmup: int) -> float:
    """Env steps/s of the device loop (actions, task math and resets on the device)."""
    from coopt_mjwarp.locomotion import DeviceLocomotion
    from coopt_mjwarp.shard import MjwarpShard

    robots = [space.to_robot(d) for d in designs]
    loco = DeviceLocomotion(MjwarpShard(sim.device), robots, task, seed=0)
    loco.reset_device()
    gen = torch.Generator(device=loco.dev).manual_seed(0)
    shape = (len(robots), loco.jmask.shape[1])

    def one() -> None:
        a = torch.rand(shape, generator=gen, device=loco.dev, dtype=torch.float64) * 2 - 1
        _, _, terminated, truncated, _ = loco.step_device(a)
        done = terminated | truncated
        if bool(done.any()):
            loco.reset_device(done.nonzero().flatten().cpu().numpy())

    for _ in range(warmup):
        one()
    if loco.dev.type == "cuda":
        torch.cuda.synchronize(loco.dev)
    t = time.perf_counter()
    for _ in range(steps):
        one()
    if loco.dev.type == "cuda":
        torch.cuda.synchronize(loco.dev)
    return steps * len(robots) / (time.perf_counter() - t)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--device", default="cpu", help="Warp device: cpu or cuda (cuda:N)")
    parser.add_argument("--designs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=50, help="timed control steps")
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--robots", nargs="+", default=["hopper", "ant"], choices=sorted(SPACES))
    parser.add_argument("--no-mujoco", action="store_true", help="skip the mujoco comparison")
    parser.add_argument("--out", help="also write the results as JSON here")
    args = parser.parse_args()
    task = LocomotionTask()
    task.name = "locomotion"
    rows = []
    for robot in args.robots:
        space = SPACES[robot]()
        space.name = robot
        designs = space.sample(args.designs, np.random.default_rng(0))
        sim = MjwarpSimulator(device=args.device)
        sim.name = "mjwarp"
        t = time.perf_counter()
        rates = {"mjwarp batch": batch_rate(sim, space, designs, task, args.steps, args.warmup)}
        first = time.perf_counter() - t
        rates["mjwarp device"] = device_rate(sim, space, designs, task, args.steps, args.warmup)
        if not args.no_mujoco:
            ref = MujocoSimulator()
            ref.name = "mujoco"
            rates["mujoco batch"] = batch_rate(ref, space, designs, task, args.steps, args.warmup)
        for name, rate in rates.items():
            rows.append({"robot": robot, "designs": args.designs, "engine": name, "device": args.device,
                         "env_steps_per_s": rate})
            print(f"{robot:7s} {args.designs:5d} designs  {name:14s} {rate:10.0f} env steps/s")
        print(f"{robot:7s} mjwarp batch wall time (build, kernels, warm-up and timed steps): {first:.1f} s")
    if args.out:
        meta = {"date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "machine": platform.platform(),
                "processor": platform.processor(), "args": vars(args)}
        with open(args.out, "w") as f:
            json.dump({"meta": meta, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
