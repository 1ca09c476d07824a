"""Stable-Baselines3 PPO on coopt's gymnasium ids: a grammar robot and the soft crawler.

Trains SB3's PPO (its defaults, except a shorter rollout on the 20-step crawler episodes) for
``--steps`` env steps on each chosen id and prints the mean deterministic return before and after
training, with the wall time, one JSON line per id::

    OMP_NUM_THREADS=1 python bench/gym/sb3_grammar_crawler.py --steps 20000
    python bench/gym/sb3_grammar_crawler.py --only grammar --grammar-design 7 --terrain flat

The crawler's steps cost about 0.3 s of CPU each (reduced order): 20k steps take hours; ``--only
grammar`` or a smaller ``--crawler-steps`` keeps a run short.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import gymnasium as gym
import numpy as np


def evaluate(model: Any, env: gym.Env, episodes: int, seed: int) -> float:
    """Mean undiscounted return of ``model``'s deterministic policy over ``episodes`` episodes."""
    returns = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def run(name: str, make: Any, steps: int, episodes: int, seed: int, ppo: dict[str, Any]) -> dict[str, Any]:
    """Train PPO on ``make()`` for ``steps`` env steps; return the before/after record."""
    from stable_baselines3 import PPO

    env, eval_env = make(), make()
    model = PPO("MlpPolicy", env, seed=seed, verbose=0, **ppo)
    before = evaluate(model, eval_env, episodes, seed=10_000)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - start
    after = evaluate(model, eval_env, episodes, seed=10_000)
    return {"env": name, "steps": steps, "ppo": ppo, "eval_episodes": episodes, "return_before": round(before, 3),
            "return_after": round(after, 3), "train_wall_s": round(wall, 1), "env_steps_per_s": round(steps / wall, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20_000, help="training env steps per id")
    ap.add_argument("--crawler-steps", type=int, default=None, help="training steps on the crawler (default --steps)")
    ap.add_argument("--only", choices=["grammar", "crawler"], default=None, help="run one id only")
    ap.add_argument("--grammar-id", default="coopt/Grammar-mujoco-v0")
    ap.add_argument("--grammar-design", type=int, default=7, help="sample index of the grammar design")
    ap.add_argument("--grammar", default="hexapod")
    ap.add_argument("--terrain", default="flat", choices=["flat", "gaps", "walls"])
    ap.add_argument("--crawler-design", type=int, nargs=8, default=[1, 1, 0, 0, 2, 2, 0, 0])
    ap.add_argument("--episodes", type=int, default=3, help="evaluation episodes (the crawler is deterministic: 1)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    args = ap.parse_args()

    import coopt_grammar  # noqa: F401  (registers the ids)
    import coopt_soft_fem  # noqa: F401
    import torch

    torch.set_num_threads(args.threads)
    if args.only in (None, "grammar"):
        def make_grammar() -> gym.Env:
            return gym.make(args.grammar_id, design=args.grammar_design, grammar=args.grammar, terrain=args.terrain)

        name = f"{args.grammar_id} design={args.grammar_design} grammar={args.grammar} terrain={args.terrain}"
        print(json.dumps(run(name, make_grammar, args.steps, args.episodes, args.seed, {})), flush=True)
    if args.only in (None, "crawler"):
        design = tuple(args.crawler_design)

        def make_crawler() -> gym.Env:
            return gym.wrappers.RescaleAction(gym.make("coopt/SoftCrawler-v0", design=design), -1, 1)

        steps = args.crawler_steps if args.crawler_steps is not None else args.steps
        ppo = {"n_steps": 100, "batch_size": 50}  # 5 episodes of 20 steps per rollout
        print(json.dumps(run(f"coopt/SoftCrawler-v0 design={design}", make_crawler, steps, 1, args.seed, ppo)),
              flush=True)


if __name__ == "__main__":
    main()
