"""The ``ppo`` trainer: design-conditioned PPO as a :class:`~coopt_core.trainer.ControllerTrainer`."""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from coopt_core.batch import DesignBatchEnv
from coopt_core.design_space import Design
from coopt_core.errors import ConfigError, IncompatibleComponentsError
from coopt_core.trainer import ControllerTrainer, TrainResult
from coopt_rl.gym_env import run_episodes, set_threads
from coopt_rl.policy import GaussianMLPPolicy
from coopt_rl.ppo import PPO, PPOConfig

if TYPE_CHECKING:
    from coopt_core.run_context import RunContext


class PPOTrainer(ControllerTrainer):
    """PPO on batches of (possibly different) designs, with a policy conditioned on design features.

    Each :meth:`train` call builds ``ctx.simulator.make_batch`` over its designs (or keeps the last
    batch when the designs are the same, so long episodes continue across calls), collects about
    ``env_steps`` steps in iterations of ``n_steps`` steps per design, and updates after each. Give
    every design at least one episode length of steps per call so that each gets a return.

    Args:
        n_steps: Steps per design per PPO iteration.
        epochs: Passes over each rollout.
        minibatches: Minibatches per pass (large minibatches are much faster per sample on CPU).
        lr: Initial learning rate.
        lr_min: Lower bound of the KL-adaptive learning rate.
        lr_max: Upper bound of the KL-adaptive learning rate.
        target_kl: KL divergence the learning rate adapts toward.
        adaptive_lr: Whether to adapt the learning rate (otherwise it stays ``lr``).
        gamma: Discount.
        gae_lambda: GAE lambda.
        clip: PPO clip range.
        vf_coef: Value-loss weight.
        ent_coef: Entropy bonus weight.
        max_grad_norm: Gradient-norm clip.
        norm_obs: Normalize observations by running statistics.
        norm_reward: Scale rewards by the running std of the discounted return.
        hidden: Hidden layer sizes of actor and critic (3 x 128 tanh in the thesis).
        log_std_init: Initial action log-std (actions live in [-1, 1]).
        threads: Torch/BLAS threads; null keeps what the runner set (the free cores, or the run's
            ``threads``), ``"auto"`` re-measures the free cores.
        keep_episodes: Keep the batch env between calls with identical designs.
    """

    def __init__(
        self,
        n_steps: int = 512,
        epochs: int = 10,
        minibatches: int = 4,
        lr: float = 3e-4,
        lr_min: float = 1e-5,
        lr_max: float = 3e-3,
        target_kl: float = 0.02,
        adaptive_lr: bool = True,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip: float = 0.2,
        vf_coef: float = 0.5,
        ent_coef: float = 0.0,
        max_grad_norm: float = 1.0,
        norm_obs: bool = True,
        norm_reward: bool = True,
        hidden: Sequence[int] = (128, 128, 128),
        log_std_init: float = 0.0,
        threads: int | str | None = None,
        keep_episodes: bool = True,
    ) -> None:
        self.config = PPOConfig(
            n_steps=n_steps, epochs=epochs, minibatches=minibatches, lr=lr, lr_min=lr_min, lr_max=lr_max,
            target_kl=target_kl, adaptive_lr=adaptive_lr, gamma=gamma, gae_lambda=gae_lambda, clip=clip,
            vf_coef=vf_coef, ent_coef=ent_coef, max_grad_norm=max_grad_norm, norm_obs=norm_obs,
            norm_reward=norm_reward,
        )
        if not hidden or any(int(h) < 1 for h in hidden):
            raise ConfigError(f"trainer.hidden must be a non-empty list of positive sizes; got {list(hidden)}.")
        if threads is not None and threads != "auto" and (isinstance(threads, str) or int(threads) < 1):
            raise ConfigError(f"trainer.threads must be 'auto' or a positive integer; got {threads!r}.")
        self.hidden = [int(h) for h in hidden]
        self.log_std_init = float(log_std_init)
        self.threads = threads
        self.keep_episodes = bool(keep_episodes)
        self.env: DesignBatchEnv | None = None
        self._env_key: str | None = None
        self._env_age = 0  # env steps per design since the batch was built

    # -- ControllerTrainer --------------------------------------------------------------------
    def _setup(self, ctx: RunContext) -> None:
        if self.threads is not None:
            set_threads(self.threads)
        self._close_env()
        probe = ctx.simulator.make_batch(ctx.space, [ctx.space.default()], ctx.task, seed=0)
        self.obs_dim, self.act_dim = probe.obs_dim, probe.act_dim
        self.feat_dim = int(np.asarray(probe.features).reshape(1, -1).shape[1])
        probe.close()
        self.controller = GaussianMLPPolicy(
            self.obs_dim, self.act_dim, self.feat_dim, hidden=self.hidden, log_std_init=self.log_std_init,
            generator=ctx.torch_gen,
        )
        self.learner = PPO(self.controller, self.config, ctx.torch_gen)

    def _make_batch(self, designs: list[Design], seed: int) -> DesignBatchEnv:
        env = self.ctx.simulator.make_batch(self.ctx.space, designs, self.ctx.task, seed=seed)
        feat_dim = int(np.asarray(env.features).reshape(env.num_envs, -1).shape[1])
        if (env.obs_dim, env.act_dim, feat_dim) != (self.obs_dim, self.act_dim, self.feat_dim):
            env.close()
            raise IncompatibleComponentsError(
                f"Trainer 'ppo' built its policy for observations of size {self.obs_dim}, actions of size "
                f"{self.act_dim} and {self.feat_dim} design features (the default design of "
                f"'{self.ctx.space.name}'), but simulator '{self.ctx.simulator.name}' gave a batch with "
                f"{env.obs_dim}, {env.act_dim} and {feat_dim}. PPO needs one padded size for all designs; for spaces "
                "whose designs differ in size, such as graph grammars, use trainer=nlimb_ppo (with "
                "trainer.policy=mlp for this MLP policy on padded observations)."
            )
        return env

    def _close_env(self) -> None:
        if self.env is not None:
            self.env.close()
        self.env, self._env_key = None, None

    def _train(self, designs: list[Design], env_steps: int) -> TrainResult:
        key = json.dumps([self.ctx.space.to_json(d) for d in designs], sort_keys=True)
        task = self.ctx.task
        # a task that resamples its obstacles gets a new batch (so a new layout) once per episode length
        new_layout = bool(getattr(task, "resamples_terrain", False)) and self._env_age >= int(task.max_steps)
        if new_layout or not (self.keep_episodes and key == self._env_key and self.env is not None):
            self._close_env()
            self.env = self._make_batch(designs, self.ctx.next_seed())
            self._env_key, self._env_age = key, 0
            self.learner.attach(self.env, seed=self.ctx.next_seed())
        t0 = time.perf_counter()
        timing0 = dict(self.learner.timing)
        episodes, metrics, steps = self.learner.learn(env_steps)
        wall = time.perf_counter() - t0
        self._env_age += steps // len(designs)
        returns = np.full(len(designs), np.nan)
        for i in range(len(designs)):
            rets = [e.ret for e in episodes if e.index == i]
            if rets:
                returns[i] = float(np.mean(rets))
        metrics = dict(metrics)
        metrics["steps_per_s"] = steps / max(wall, 1e-9)
        metrics["update_frac"] = (self.learner.timing["update_s"] - timing0["update_s"]) / max(wall, 1e-9)
        metrics["episodes"] = float(len(episodes))
        if episodes:
            metrics["episode_length"] = float(np.mean([e.length for e in episodes]))
        return TrainResult(returns, steps, episodes, metrics)

    def _evaluate(self, design: Design, episodes: int, seed: int) -> float:
        env = self._make_batch([design] * max(1, episodes), seed)
        try:
            returns = run_episodes(self.controller, env, seed)
        finally:
            env.close()
        return float(np.nanmean(returns)) if np.isfinite(returns).any() else float("nan")

    def render(self, design: Design, path: str, seconds: float = 5.0) -> str | None:
        """Write ``path + ".mp4"``: the deterministic policy on ``design`` for ``seconds``.

        Needs a batch env with ``render(index, width, height)`` (the rigid-body simulators have it);
        returns None where the simulator cannot render or rendering fails (no GL, no ffmpeg).
        """
        import warnings

        env = self._make_batch([self.ctx.space.validate(design)], seed=self.ctx.seed)
        if not callable(getattr(env, "render", None)):
            env.close()
            return None
        params = getattr(self.ctx.task, "params", {}) or {}
        dt = float(params.get("timestep", 0.004125)) * int(params.get("frame_skip", 4))
        fps = 30
        every = max(1, round(1.0 / (fps * dt)))
        out = f"{path}.mp4"
        try:
            from pathlib import Path

            import imageio_ffmpeg

            Path(out).parent.mkdir(parents=True, exist_ok=True)
            obs = torch.as_tensor(env.reset(seed=self.ctx.seed))
            feats = torch.as_tensor(np.asarray(env.features, dtype=np.float32).reshape(1, -1))
            mask = torch.as_tensor(env.obs_mask, dtype=torch.float32)
            writer = None
            for t in range(int(seconds / dt)):
                if t % every == 0:
                    frame = np.asarray(env.render(0, 320, 240), dtype=np.uint8)
                    if writer is None:
                        writer = imageio_ffmpeg.write_frames(out, (frame.shape[1], frame.shape[0]), fps=fps,
                                                             macro_block_size=1)
                        writer.send(None)
                    writer.send(np.ascontiguousarray(frame[..., :3]))
                step = env.step(self.controller.act(obs, feats, mask).numpy())
                obs = torch.as_tensor(step.obs)
            if writer is not None:
                writer.close()
        except Exception as exc:  # rendering is a nicety: never fail a finished run over it
            warnings.warn(f"ppo: could not render the design ({type(exc).__name__}: {exc})", stacklevel=2)
            return None
        finally:
            env.close()
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"learner": self.learner.state_dict(), "config": asdict(self.config)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.learner.load_state_dict(state["learner"])
        self._close_env()
