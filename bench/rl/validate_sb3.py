"""Validate coopt's PPO against Stable-Baselines3 PPO on a gymnasium env, in one process, same settings.

Both use 8 envs stepped in this process (SB3: DummyVecEnv + VecNormalize for observations and rewards;
ours: the same normalizations built in), a 3 x 128 tanh actor and critic, 512 steps per env per
iteration, gamma 0.99, GAE 0.95, clip 0.2, 10 epochs. SB3 keeps its default minibatch of 64; ours cuts
the 4096-sample rollout into 4 minibatches and adapts the learning rate to the KL. Reported: mean
deterministic return over 10 evaluation episodes at the end, training env-steps/s and the share of
wall time spent in the PPO update.

    OMP_NUM_THREADS=1 python bench/rl/validate_sb3.py --env Hopper-v5 --steps 100000 --seeds 0 --impl both
    OMP_NUM_THREADS=1 python bench/rl/validate_sb3.py --env coopt/Hopper-mujoco-v0 --import coopt_roboschool

Needs the root ``bench`` extra: ``pip install -e '.[bench]'``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import torch


def run_ours(env_id: str, steps: int, seed: int, threads: int, **ppo: float) -> dict:
    from coopt_rl.gym_env import evaluate_gym, train_gym

    res = train_gym(env_id, steps, n_envs=8, seed=seed, n_steps=512, threads=threads, **ppo)
    ret = evaluate_gym(res.learner.policy, env_id, episodes=10, seed=10_000 + seed)
    return {"impl": "coopt-ppo", "env": env_id, "seed": seed, "steps": res.env_steps, "eval_return": ret,
            "train_return_last": res.curve[-1][1] if res.curve else float("nan"),
            "steps_per_s": res.env_steps / res.wall_s, "update_frac": res.update_fraction, "wall_s": res.wall_s}


def run_sb3(env_id: str, steps: int, seed: int, threads: int) -> dict:
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(threads)
    venv = VecNormalize(make_vec_env(env_id, n_envs=8, seed=seed, vec_env_cls=DummyVecEnv), gamma=0.99)
    model = PPO("MlpPolicy", venv, n_steps=512, batch_size=64, n_epochs=10, gamma=0.99, gae_lambda=0.95,
                clip_range=0.2, learning_rate=3e-4, seed=seed, device="cpu", verbose=0,
                policy_kwargs={"net_arch": {"pi": [128] * 3, "vf": [128] * 3}, "activation_fn": torch.nn.Tanh})
    spent = {"train": 0.0}
    orig_train = model.train

    def timed_train() -> None:
        t = time.perf_counter()
        orig_train()
        spent["train"] += time.perf_counter() - t

    model.train = timed_train  # type: ignore[method-assign]
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - t0
    venv.training = False
    venv.norm_reward = False
    returns = []
    env = gym.make(env_id)
    for ep in range(10):
        obs, _ = env.reset(seed=10_000 + seed + ep)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(venv.normalize_obs(obs[None]), deterministic=True)
            obs, r, term, trunc, _ = env.step(action[0])
            total += float(r)
            done = term or trunc
        returns.append(total)
    return {"impl": "sb3-ppo", "env": env_id, "seed": seed, "steps": int(model.num_timesteps),
            "eval_return": float(np.mean(returns)), "steps_per_s": model.num_timesteps / wall,
            "update_frac": spent["train"] / wall, "wall_s": wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--env", default="Hopper-v5")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--impl", choices=["ours", "sb3", "both"], default="both")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None, help="append JSON lines here")
    ap.add_argument("--ppo", nargs="*", default=[], metavar="KEY=VALUE",
                    help="our PPO's settings other than the defaults, e.g. minibatches=32 log_std_init=-0.5")
    ap.add_argument("--import", dest="imports", nargs="*", default=[],
                    help="modules that register env ids, e.g. coopt_roboschool for coopt/Hopper-mujoco-v0")
    args = ap.parse_args()
    import importlib

    for mod in args.imports:
        importlib.import_module(mod)
    impls = ["ours", "sb3"] if args.impl == "both" else [args.impl]
    for seed in args.seeds:
        for impl in impls:
            if impl == "ours":
                ppo = {k: (int(v) if v.lstrip("-").isdigit() else float(v)) for k, v in
                       (kv.split("=", 1) for kv in args.ppo)}
                rec = run_ours(args.env, args.steps, seed, args.threads, **ppo)
                rec["ppo"] = ppo
            else:
                rec = run_sb3(args.env, args.steps, seed, args.threads)
            rec.update(machine=f"{platform.node()} {torch.get_num_threads()} torch threads",
                       date=time.strftime("%F %T"))
            line = json.dumps(rec)
            print(line, flush=True)
            if args.out:
                with open(args.out, "a") as fh:
                    fh.write(line + "\n")


if __name__ == "__main__":
    main()
