"""Our PPO on any gymnasium environment (no design): for validation against other implementations."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from coopt_core.batch import DesignBatchEnv, EpisodeRecord, SerialDesignBatchEnv
from coopt_core.errors import ConfigError
from coopt_core.registry import check_fields
from coopt_rl.policy import GaussianMLPPolicy
from coopt_rl.ppo import PPO, PPOConfig


class GymBatchEnv(SerialDesignBatchEnv):
    """``n`` copies of a gymnasium env as a design batch with no design features.

    Args:
        make_env: An env id (``"Pendulum-v1"``) or a function returning a new env.
        n_envs: Number of copies.
        seed: Seed of the first reset (copy ``i`` gets ``seed + i``).
        **kwargs: Passed to ``gymnasium.make`` when ``make_env`` is an id.
    """

    def __init__(self, make_env: str | Callable[[], gym.Env], n_envs: int = 8, seed: int | None = None, **kwargs: Any):
        if n_envs < 1:
            raise ConfigError(f"n_envs must be >= 1, got {n_envs}.")
        factory = (lambda: gym.make(make_env, **kwargs)) if isinstance(make_env, str) else make_env
        envs = [factory() for _ in range(n_envs)]
        if not isinstance(envs[0].action_space, gym.spaces.Box):
            raise ConfigError(f"Our PPO needs a continuous (Box) action space; got {envs[0].action_space}.")
        super().__init__(envs, designs=[None] * n_envs, features=[np.zeros(0, np.float32)] * n_envs, seed=seed)


@dataclass
class GymTrainResult:
    """What :func:`train_gym` measured.

    Attributes:
        learner: The trained PPO learner (``learner.policy`` is the controller).
        env_steps: Steps collected.
        episodes: Every finished episode, in order.
        curve: ``(env_steps, mean return of the episodes finished in that iteration)`` pairs.
        wall_s: Wall time of training.
        update_fraction: Share of the wall time spent in PPO updates.
    """

    learner: PPO
    env_steps: int
    episodes: list[EpisodeRecord] = field(default_factory=list)
    curve: list[tuple[int, float]] = field(default_factory=list)
    wall_s: float = 0.0
    update_fraction: float = 0.0


def set_threads(threads: int | str = "auto") -> int:
    """Set torch/BLAS threads; ``"auto"`` takes the cores not busy with other processes."""
    from coopt_core.threads import configure_threads

    if threads != "auto" and (isinstance(threads, str) or int(threads) < 1):
        raise ConfigError(f"threads must be 'auto' or a positive integer, got {threads!r}.")
    return configure_threads(None if threads == "auto" else int(threads))


def train_gym(
    make_env: str | Callable[[], gym.Env],
    total_steps: int,
    n_envs: int = 8,
    seed: int = 0,
    hidden: tuple[int, ...] = (128, 128, 128),
    log_std_init: float = 0.0,
    threads: int | str = "auto",
    callback: Callable[[int, float], None] | None = None,
    **ppo_kwargs: Any,
) -> GymTrainResult:
    """Train our PPO on a gymnasium env.

    Args:
        make_env: Env id or factory.
        total_steps: Environment steps to collect (all envs together).
        n_envs: Parallel copies (stepped serially in this process).
        seed: Seed of the network initialization, action noise and env resets.
        hidden: Hidden layer sizes.
        log_std_init: Initial action log-std.
        threads: Torch threads (``"auto"``: free cores).
        callback: Called with ``(env_steps, mean_return)`` after each iteration.
        **ppo_kwargs: :class:`PPOConfig` fields.

    Returns:
        A :class:`GymTrainResult`.
    """
    import time

    check_fields(PPOConfig, ppo_kwargs, "PPO")
    set_threads(threads)
    gen = torch.Generator().manual_seed(int(seed))
    env = GymBatchEnv(make_env, n_envs=n_envs, seed=seed)
    policy = GaussianMLPPolicy(env.obs_dim, env.act_dim, 0, hidden=hidden, log_std_init=log_std_init, generator=gen)
    learner = PPO(policy, PPOConfig(**ppo_kwargs), gen)
    learner.attach(env, seed=seed)
    result = GymTrainResult(learner, 0)
    t0 = time.perf_counter()
    while result.env_steps < total_steps:
        episodes, _, steps = learner.learn(min(learner.cfg.n_steps * n_envs, total_steps - result.env_steps))
        result.env_steps += steps
        result.episodes.extend(episodes)
        if episodes:
            mean = float(np.mean([e.ret for e in episodes]))
            result.curve.append((result.env_steps, mean))
            if callback is not None:
                callback(result.env_steps, mean)
    result.wall_s = time.perf_counter() - t0
    result.update_fraction = learner.timing["update_s"] / max(result.wall_s, 1e-9)
    env.close()
    return result


def evaluate_gym(
    policy: GaussianMLPPolicy, make_env: str | Callable[[], gym.Env], episodes: int = 5, seed: int = 1000
) -> float:
    """Mean return of the deterministic policy over ``episodes`` episodes (one env each, in parallel)."""
    env = GymBatchEnv(make_env, n_envs=episodes, seed=seed)
    returns = run_episodes(policy, env, seed)
    env.close()
    return float(np.mean(returns))


@torch.no_grad()
def run_episodes(policy: GaussianMLPPolicy, env: DesignBatchEnv, seed: int, max_steps: int = 100_000) -> np.ndarray:
    """Return of the first episode of every env of ``env`` under the deterministic policy."""
    obs = torch.as_tensor(env.reset(seed=seed))
    feats = torch.as_tensor(np.asarray(env.features, dtype=np.float32).reshape(env.num_envs, -1))
    mask = torch.as_tensor(env.obs_mask, dtype=torch.float32)
    returns = np.full(env.num_envs, np.nan)
    for _ in range(max_steps):
        step = env.step(policy.act(obs, feats, mask))  # a device batch keeps the tensor on its device
        for ep in step.episodes:
            if np.isnan(returns[ep.index]):
                returns[ep.index] = ep.ret
        if not np.isnan(returns).any():
            break
        obs = torch.as_tensor(step.obs)
    return returns
