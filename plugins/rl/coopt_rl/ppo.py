"""Proximal policy optimization over a :class:`~coopt_core.batch.DesignBatchEnv`.

One iteration collects ``n_steps`` steps from every design of the batch, computes GAE advantages
(bootstrapping truncated episodes from their final observation), and runs ``epochs`` passes of
``minibatches`` large minibatches of the clipped surrogate plus value loss. The learning rate adapts
to the measured KL divergence (Schulman et al. 2017, sec. 4): once per iteration, from the KL
between the collecting policy and the policy during the last epoch, by a factor 1.5 toward
``target_kl``. Observations are
normalized by running statistics (inside the policy) and rewards are divided by the running standard
deviation of the discounted return (as SB3's ``VecNormalize``); both normalizers are updated once
per rollout.

Devices: the learner works where its policy's parameters are (the ``ppo`` trainer's ``device``).
The rollout buffers, advantages, normalizers and updates live there. A batch may return its
observations, rewards and episode ends as numpy arrays, which are copied to the device once per
step, or as torch tensors already on the device (a batch that simulates there), which are used as
they are, without a copy through the host. Actions go to the batch as the tensor the policy
made (:meth:`~coopt_core.batch.DesignBatchEnv.step` copies it to the host for a numpy batch and
keeps it on the device for a batch that declares one). Random numbers come from the learner's
generator on its own device (the run's CPU generator) and are moved, so a seed gives the same
actions and minibatches on every device.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
import torch

from coopt_core.batch import DesignBatchEnv, EpisodeRecord
from coopt_core.device import generator_device, to_device
from coopt_core.errors import ConfigError, shown
from coopt_rl.normalizer import RunningMeanStd
from coopt_rl.policy import GaussianMLPPolicy


@dataclass
class PPOConfig:
    """PPO hyperparameters (see the ``trainer/ppo.yaml`` config for the defaults' rationale)."""

    n_steps: int = 512
    epochs: int = 10
    minibatches: int = 4
    lr: float = 3e-4
    lr_min: float = 1e-5
    lr_max: float = 3e-3
    target_kl: float = 0.02
    adaptive_lr: bool = True
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    vf_coef: float = 0.5
    ent_coef: float = 0.0
    max_grad_norm: float = 1.0
    norm_obs: bool = True
    norm_reward: bool = True
    clip_obs: float = 10.0
    clip_reward: float = 10.0

    def __post_init__(self) -> None:
        checks = [
            ("n_steps", self.n_steps >= 1, ">= 1"), ("epochs", self.epochs >= 1, ">= 1"),
            ("minibatches", self.minibatches >= 1, ">= 1"), ("lr", self.lr > 0, "> 0"),
            ("lr_min", 0 < self.lr_min <= self.lr_max, f"in (0, lr_max={self.lr_max:g}]"),
            ("target_kl", self.target_kl > 0, "> 0"), ("gamma", 0 <= self.gamma < 1, "in [0, 1)"),
            ("gae_lambda", 0 <= self.gae_lambda <= 1, "in [0, 1]"), ("clip", self.clip > 0, "> 0"),
            ("vf_coef", self.vf_coef >= 0, ">= 0"), ("max_grad_norm", self.max_grad_norm > 0, "> 0"),
        ]
        for key, ok, rule in checks:
            if not ok:
                raise ConfigError(f"trainer.{key}={shown(getattr(self, key))} is out of range for 'ppo': it must be "
                                  f"{rule}.")

    @classmethod
    def keys(cls) -> list[str]:
        """Names of all hyperparameters."""
        return [f.name for f in fields(cls)]


def gae(rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor, gamma: float, lam: float) -> torch.Tensor:
    """Generalized advantage estimates.

    Args:
        rewards: ``(T, N)`` rewards (truncations already bootstrapped into them).
        values: ``(T + 1, N)`` state values, the last row for the observation after the rollout.
        dones: ``(T, N)`` 1.0 where the episode ended at that step.
        gamma: Discount.
        lam: GAE lambda.

    Returns:
        ``(T, N)`` advantages.
    """
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(rewards[0])
    for t in reversed(range(rewards.shape[0])):
        nonterminal = 1.0 - dones[t]
        delta = rewards[t] + gamma * values[t + 1] * nonterminal - values[t]
        last = delta + gamma * lam * nonterminal * last
        adv[t] = last
    return adv


@dataclass
class Rollout:
    """Tensors of one rollout, shape ``(T, N, ...)``."""

    inputs: torch.Tensor
    actions: torch.Tensor
    logp: torch.Tensor
    values: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    act_mask: torch.Tensor


class PPO:
    """The PPO learner: owns the policy's optimizer and the return normalizer.

    Args:
        policy: The actor-critic; the learner works on the device of its parameters.
        config: Hyperparameters.
        generator: Source of all sampling randomness (actions, minibatch order), drawn on the
            generator's own device and moved to the policy's.
    """

    def __init__(self, policy: GaussianMLPPolicy, config: PPOConfig, generator: torch.Generator) -> None:
        self.policy = policy
        self.cfg = config
        self.gen = generator
        self.device = policy.log_std.device
        self.lr = float(config.lr)
        self.optimizer = torch.optim.Adam(policy.parameters(), lr=self.lr, eps=1e-5)
        self.ret_rms = RunningMeanStd(()).to(self.device)
        self.env: DesignBatchEnv | None = None
        self.timing = {"collect_s": 0.0, "update_s": 0.0}

    # -- environment ----------------------------------------------------------------------------
    def attach(self, env: DesignBatchEnv, seed: int | None = None, episodes: dict[str, Any] | None = None) -> None:
        """Start collecting from ``env``: reset with ``seed``, or continue its episodes.

        Args:
            env: The batch.
            seed: Seed of the reset.
            episodes: Where ``env`` continues the episodes of another batch (restored from its
                snapshot), that batch's :meth:`episode_state`; ``env`` is then not reset.
        """
        self.env = env
        dev = self.device
        if episodes is None:
            self._obs = to_device(env.reset(seed=seed), dev, torch.float32)
        else:
            self._obs = to_device(episodes["obs"], dev, torch.float32)
        self._feats = to_device(np.asarray(env.features, dtype=np.float32).reshape(env.num_envs, -1), dev)
        self._obs_mask = to_device(env.obs_mask, dev, torch.float32)
        self._act_mask = to_device(env.act_mask, dev, torch.float32)
        self._disc_ret = torch.zeros(env.num_envs, dtype=torch.float64, device=dev)
        if episodes is not None:
            obs, disc = episodes["obs"], episodes["disc_ret"]
            if tuple(obs.shape) != (env.num_envs, env.obs_dim) or tuple(disc.shape) != (env.num_envs,):
                raise ValueError(f"episodes of observations {tuple(obs.shape)} and returns {tuple(disc.shape)} for a "
                                 f"batch of {env.num_envs} designs with observations of size {env.obs_dim}")
            self._disc_ret = to_device(disc, dev, torch.float64)

    def episode_state(self) -> dict[str, torch.Tensor]:
        """What collecting from the attached env carries from one step to the next: its last
        observations and each episode's discounted return so far (CPU tensors)."""
        assert self.env is not None, "attach an environment first"
        return {"obs": self._obs.detach().cpu().clone(), "disc_ret": self._disc_ret.detach().cpu().clone()}

    def _inputs(self, obs: torch.Tensor) -> torch.Tensor:
        return self.policy.inputs(obs, self._feats, self._obs_mask)

    def _randn(self, *shape: int) -> torch.Tensor:
        return torch.randn(shape, generator=self.gen, device=generator_device(self.gen)).to(self.device)

    # -- one iteration --------------------------------------------------------------------------
    @torch.no_grad()
    def collect(self, n_steps: int) -> tuple[Rollout, list[EpisodeRecord]]:
        """Run the policy for ``n_steps`` steps of every env; return the rollout and finished episodes.

        The buffers live on the learner's device; each step's observations, rewards and episode ends
        are copied there once (or taken as they are where the batch returns tensors on the device).
        The normalizers are updated once per rollout, from all its observations and discounted
        returns (per-step updates of tiny batches cost more than the policy's forward pass).
        """
        assert self.env is not None, "attach an environment first"
        cfg, env, pol, dev = self.cfg, self.env, self.policy, self.device
        n = env.num_envs
        inputs = torch.zeros(n_steps + 1, n, self._obs.shape[1] + self._feats.shape[1], device=dev)
        raw_obs = torch.zeros(n_steps, n, self._obs.shape[1], device=dev)
        noise = torch.zeros(n_steps, n, env.act_dim, device=dev)
        actions = torch.zeros(n_steps, n, env.act_dim, device=dev)
        raw_rewards = torch.zeros(n_steps, n, dtype=torch.float64, device=dev)
        dones = torch.zeros(n_steps, n, dtype=torch.bool, device=dev)
        finals: list[tuple[int, torch.Tensor, torch.Tensor]] = []  # (t, envs, their inputs) at truncations
        episodes: list[EpisodeRecord] = []
        std = pol.log_std.exp()
        # Only the actor runs per step; values and log-probabilities are batched after the loop.
        for t in range(n_steps):
            raw_obs[t] = self._obs
            x = self._inputs(self._obs)
            eps = self._randn(n, env.act_dim)
            a = pol.actor(x) + std * eps
            step = env.step(a.clamp(-1.0, 1.0))
            truncated = to_device(step.truncated, dev, torch.bool)
            trunc = torch.nonzero(truncated).reshape(-1)
            if trunc.numel():  # bootstrap time-limit truncations from the observation that ended them
                final = to_device(step.final_obs, dev, torch.float32)[trunc]
                finals.append((t, trunc, pol.inputs(final, self._feats[trunc], self._obs_mask[trunc])))
            inputs[t], noise[t], actions[t] = x, eps, a
            raw_rewards[t] = to_device(step.reward, dev, torch.float64)
            dones[t] = to_device(step.terminated, dev, torch.bool) | truncated
            episodes.extend(step.episodes)
            self._obs = to_device(step.obs, dev, torch.float32)
        inputs[n_steps] = self._inputs(self._obs)
        values = pol.value(inputs)
        inputs = inputs[:-1]
        bootstrap = torch.zeros(n_steps, n, device=dev)
        if finals:
            vf = pol.value(torch.cat([f[2] for f in finals]))
            rows = torch.cat([torch.full((len(f[1]),), f[0], device=dev) for f in finals])
            cols = torch.cat([f[1] for f in finals])
            bootstrap[rows, cols] = cfg.gamma * vf
        # log N(a; mean, std) with a = mean + std * eps, over real action entries
        act_mask = self._act_mask
        logp = ((-0.5 * noise**2 - pol.log_std - 0.5 * math.log(2 * math.pi)) * act_mask).sum(-1)
        rewards = raw_rewards.float()
        if cfg.norm_reward:
            disc = torch.zeros(n_steps, n, dtype=torch.float64, device=dev)
            running = self._disc_ret
            for t in range(n_steps):
                running = running * cfg.gamma + raw_rewards[t]
                disc[t] = running
                running = torch.where(dones[t], 0.0, running)
            self._disc_ret = running
            self.ret_rms.update(disc.reshape(-1))
            scale = float((self.ret_rms.var + 1e-8).sqrt())
            rewards = (rewards / scale).clamp(-cfg.clip_reward, cfg.clip_reward)
        rewards = rewards + bootstrap
        done_f = dones.float()
        if cfg.norm_obs:
            mask = (self._obs_mask > 0).expand(n_steps, n, -1).reshape(n_steps * n, -1)
            pol.obs_rms.update(raw_obs.reshape(n_steps * n, -1), mask)
        adv = gae(rewards, values, done_f, cfg.gamma, cfg.gae_lambda)
        mask = self._act_mask.expand(n_steps, n, -1)
        return Rollout(inputs, actions, logp, values[:-1], adv, adv + values[:-1], mask), episodes

    def update(self, ro: Rollout) -> dict[str, float]:
        """Epochs of minibatch updates on a rollout; returns mean losses, KL and the learning rate."""
        cfg, pol = self.cfg, self.policy
        flat = {k: v.reshape(-1, *v.shape[2:]) for k, v in vars(ro).items()}
        total = flat["logp"].shape[0]
        mb = max(1, total // cfg.minibatches)
        keys = ("policy_loss", "value_loss", "policy_entropy", "kl", "clip_frac")
        rows: list[torch.Tensor] = []  # one row of statistics per minibatch, read back once at the end
        for _ in range(cfg.epochs):
            perm = torch.randperm(total, generator=self.gen, device=generator_device(self.gen)).to(self.device)
            for start in range(0, total - mb + 1, mb):
                idx = perm[start : start + mb]
                x, a, m = flat["inputs"][idx], flat["actions"][idx], flat["act_mask"][idx]
                adv = flat["advantages"][idx]
                if adv.numel() > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                mean, value = pol(x)
                logp = pol.log_prob(mean, a, m)
                log_ratio = logp - flat["logp"][idx]
                ratio = log_ratio.exp()
                surr = torch.min(ratio * adv, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * adv)
                policy_loss = -surr.mean()
                value_loss = 0.5 * (flat["returns"][idx] - value).pow(2).mean()
                entropy = pol.entropy(m).mean()
                loss = policy_loss + cfg.vf_coef * value_loss - cfg.ent_coef * entropy
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(pol.parameters(), cfg.max_grad_norm)
                self.optimizer.step()
                with torch.no_grad():
                    kl = ((ratio - 1) - log_ratio).mean()  # Schulman's unbiased k3 estimator
                    clip_frac = ((ratio - 1).abs() > cfg.clip).float().mean()
                    rows.append(torch.stack([policy_loss, value_loss, entropy, kl, clip_frac]).detach())
        stats: dict[str, list[float]] = dict(zip(keys, map(list, zip(*torch.stack(rows).tolist()))))
        out = {k: float(np.mean(v)) for k, v in stats.items()}
        # KL of the last epoch: how far this iteration moved the policy from the one that collected
        out["kl"] = float(np.mean(stats["kl"][-cfg.minibatches :]))
        if cfg.adaptive_lr:
            self._adapt_lr(out["kl"])
        out["lr"] = self.lr
        out["action_std"] = float(pol.log_std.detach().exp().mean())
        return out

    def _adapt_lr(self, kl: float) -> None:
        if kl > 2.0 * self.cfg.target_kl:
            self.lr = max(self.cfg.lr_min, self.lr / 1.5)
        elif kl < 0.5 * self.cfg.target_kl:
            self.lr = min(self.cfg.lr_max, self.lr * 1.5)
        for group in self.optimizer.param_groups:
            group["lr"] = self.lr

    def learn(self, env_steps: int) -> tuple[list[EpisodeRecord], dict[str, float], int]:
        """Iterate until about ``env_steps`` steps are collected from the attached env.

        Returns:
            Finished episodes, the last iteration's metrics, and the steps actually taken.
        """
        assert self.env is not None, "attach an environment first"
        n = self.env.num_envs
        per_env = max(1, -(-int(env_steps) // n))
        done, episodes, metrics = 0, [], {}
        while done < per_env:
            t = min(self.cfg.n_steps, per_env - done)
            t0 = time.perf_counter()
            ro, eps = self.collect(t)
            t1 = time.perf_counter()
            metrics = self.update(ro)
            self.timing["collect_s"] += t1 - t0
            self.timing["update_s"] += time.perf_counter() - t1
            episodes.extend(eps)
            done += t
        return episodes, metrics, done * n

    # -- state ----------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Policy, optimizer, return normalizer and learning rate (tensors and plain values only)."""
        return {
            "policy": self.policy.state_dict(),
            "hparams": dict(self.policy.hparams),
            "optimizer": self.optimizer.state_dict(),
            "ret_rms": self.ret_rms.state_dict(),
            "lr": self.lr,
            "config": asdict(self.cfg),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        self.policy.load_state_dict(state["policy"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.ret_rms.load_state_dict(state["ret_rms"])
        self.lr = float(state["lr"])
        for group in self.optimizer.param_groups:
            group["lr"] = self.lr
