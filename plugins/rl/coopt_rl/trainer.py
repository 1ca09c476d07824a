"""The ``ppo`` trainer: design-conditioned PPO as a :class:`~coopt_core.trainer.ControllerTrainer`."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import torch

from coopt_core.batch import DesignBatchEnv, PaddedBatchEnv
from coopt_core.design_space import Design
from coopt_core.device import resolve_device
from coopt_core.errors import ConfigError, IncompatibleComponentsError
from coopt_core.registry import check_fields
from coopt_core.simulator import EpisodicSimulator
from coopt_core.trainer import ControllerTrainer, TrainResult
from coopt_rl.gym_env import run_episodes, set_threads
from coopt_rl.ppo import PPO, PPOConfig

if TYPE_CHECKING:
    from coopt_core.run_context import RunContext


RETIRED_PARAMETERS = {
    "hidden": "the policy's sizes are the controller's: controller.hidden (controller 'mlp')",
    "log_std_init": "the policy's initial log-std is the controller's: controller.log_std_init",
    "policy": "the policy is the controller component: +controller=mlp or +controller=morphology_transformer",
}
"""Parameters trainer ``ppo`` no longer takes, and where they went."""

DEFAULT_CONTROLLER = "mlp"
"""The policy of trainer ``ppo`` where the config names no ``controller`` and the space no default."""


@dataclass
class PPOTrainerConfig(PPOConfig):
    """The parameters of trainer ``ppo``: :class:`~coopt_rl.ppo.PPOConfig` and how the trainer runs.

    Attributes:
        threads: Torch/BLAS threads; None keeps what the runner set (the free cores, or the run's
            ``threads``), ``"auto"`` re-measures the free cores.
        keep_episodes: Keep the batch env between calls with identical designs (its unfinished
            episodes go on; a checkpoint holds them where the simulator's batches snapshot).
        device: Where the policy, the rollout buffers and the updates live: ``auto``, ``cpu``,
            ``cuda`` or ``cuda:N``; None: the run's ``device`` (the CPU outside a run).
    """

    threads: Any = None
    keep_episodes: bool = True
    device: str | None = None


class PPOTrainer(ControllerTrainer):
    """PPO on batches of (possibly different) designs, with a policy conditioned on design features.

    The policy is the run's ``controller`` component (a :class:`~coopt_core.controller.PolicyFactory`;
    ``mlp`` by default, ``morphology_transformer`` for graph-grammar spaces). Batches are padded to
    the sizes the simulator declares for the space (:meth:`~coopt_core.simulator.EpisodicSimulator.padded_sizes`),
    so one policy sees any mix of designs; without such a bound every design must have the default
    design's sizes.

    Each :meth:`train` call builds ``ctx.simulator.make_batch`` over its designs (or keeps the last
    batch when the designs are the same, so long episodes continue across calls), collects about
    ``env_steps`` steps in iterations of ``n_steps`` steps per design, and updates after each. Give
    every design at least one episode length of steps per call so that each gets a return.

    Where the kept batch snapshots (:meth:`~coopt_core.batch.DesignBatchEnv.snapshot`; the MuJoCo and
    PyBullet simulators' batches do), :meth:`state_dict` holds its unfinished episodes and
    :meth:`load_state_dict` rebuilds the batch of those designs and restores them, so a resumed run
    continues them exactly; a batch that cannot snapshot is not saved, and the next call starts
    new episodes.

    The policy and the learner live on ``device`` (see :class:`~coopt_rl.ppo.PPO` for what stays
    there); evaluation and rendering step numpy batches with it from the CPU.

    Args:
        **params: The fields of :class:`PPOTrainerConfig` (the PPO hyperparameters of
            :class:`~coopt_rl.ppo.PPOConfig`, ``threads``, ``keep_episodes`` and ``device``), whose defaults
            are this trainer's.

    Raises:
        ConfigError: For an unknown parameter or an out-of-range value.
    """

    config_class: ClassVar[type] = PPOTrainerConfig
    """The trainer's parameters and their defaults (also its config schema, ``schema/trainer/ppo``)."""

    def __init__(self, **params: Any) -> None:
        check_fields(PPOTrainerConfig, params, "trainer 'ppo'", retired=RETIRED_PARAMETERS)
        settings = PPOTrainerConfig(**params)
        threads = settings.threads
        if threads is not None and threads != "auto" and (isinstance(threads, (str, bool)) or int(threads) < 1):
            raise ConfigError(f"trainer.threads must be 'auto' or a positive integer; got {threads!r}.")
        self.config = PPOConfig(**{k: getattr(settings, k) for k in PPOConfig.keys()})
        self.device = resolve_device(settings.device)
        self.threads = threads
        self.keep_episodes = bool(settings.keep_episodes)
        self.env: DesignBatchEnv | None = None
        self._env_key: str | None = None
        self._env_seed = 0  # the seed the batch was built with
        self._env_age = 0  # env steps per design since the batch was built

    # -- ControllerTrainer --------------------------------------------------------------------
    def _setup(self, ctx: RunContext) -> None:
        if self.threads is not None:
            set_threads(self.threads)
        self._close_env()
        sim = ctx.simulator
        if not isinstance(sim, EpisodicSimulator):
            raise IncompatibleComponentsError(
                f"Trainer 'ppo' steps episodes; simulator '{sim.name}' is {sim.mode}. Choose an episodic simulator."
            )
        bounds = sim.padded_sizes(ctx.space, ctx.task)
        self.padded = bounds is not None
        if bounds is None:  # every design has the default design's sizes
            probe = sim.make_batch(ctx.space, [ctx.space.default()], ctx.task, seed=0)
            bounds = (probe.obs_dim, probe.act_dim)
            probe.close()
        self.obs_dim, self.act_dim = int(bounds[0]), int(bounds[1])
        self.feat_dim = int(ctx.space.feature_dim)
        extra = dict(obs_dim=self.obs_dim, act_dim=self.act_dim, feat_dim=self.feat_dim, space=ctx.space,
                     task=ctx.task, generator=ctx.torch_gen)
        if ctx.cfg.get("controller") is None:
            self.controller = ctx.registry.create("controller", DEFAULT_CONTROLLER, {}, **extra)
        else:
            self.controller = ctx.make("controller", **extra)
        self.controller.to(self.device)  # built from the run's CPU generator, so its weights are the CPU's
        self.learner = PPO(self.controller, self.config, ctx.torch_gen)

    def _make_batch(self, designs: list[Design], seed: int) -> DesignBatchEnv:
        env = self.ctx.simulator.make_batch(self.ctx.space, designs, self.ctx.task, seed=seed)
        if self.padded and env.obs_dim <= self.obs_dim and env.act_dim <= self.act_dim:
            return PaddedBatchEnv(env, self.obs_dim, self.act_dim)
        feat_dim = int(np.asarray(env.features).reshape(env.num_envs, -1).shape[1])
        if (env.obs_dim, env.act_dim, feat_dim) != (self.obs_dim, self.act_dim, self.feat_dim):
            env.close()
            bound = "the sizes the simulator declares for the space" if self.padded else \
                f"the default design of '{self.ctx.space.name}'"
            raise IncompatibleComponentsError(
                f"Trainer 'ppo' built its policy for observations of size {self.obs_dim}, actions of size "
                f"{self.act_dim} and {self.feat_dim} design features ({bound}), but simulator "
                f"'{self.ctx.simulator.name}' gave a batch with {env.obs_dim}, {env.act_dim} and {feat_dim}. "
                "One policy needs one padded size for all designs: a space whose designs differ in size must "
                "declare a bound its simulator reads (e.g. coopt_robot.BoundedArticulatedSpace for the rigid "
                "simulators)."
            )
        return env

    def _close_env(self) -> None:
        if self.env is not None:
            self.env.close()
        self.env, self._env_key = None, None

    def _train(self, designs: list[Design], env_steps: int) -> TrainResult:
        key = json.dumps([self.ctx.space.to_json(d) for d in designs], sort_keys=True)
        task = self.ctx.task
        # e.g. a task that draws new obstacles for every batch gets a new layout once per episode length
        lifetime = task.batch_lifetime
        new_layout = lifetime is not None and self._env_age >= lifetime
        if new_layout or not (self.keep_episodes and key == self._env_key and self.env is not None):
            self._close_env()
            self._env_seed = self.ctx.next_seed()
            self.env = self._make_batch(designs, self._env_seed)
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

        Returns None where the simulator cannot render (its batch's ``render`` gives None) or
        rendering fails (no OpenGL, no ffmpeg).
        """
        import warnings

        env = self._make_batch([self.ctx.space.validate(design)], seed=self.ctx.seed)
        dt = self.ctx.task.dt or 1.0 / 30
        fps = 30
        every = max(1, round(1.0 / (fps * dt)))
        out = f"{path}.mp4"
        try:
            from pathlib import Path

            import imageio_ffmpeg

            obs = torch.as_tensor(env.reset(seed=self.ctx.seed))
            first = env.render(0, 320, 240)
            if first is None:
                return None
            Path(out).parent.mkdir(parents=True, exist_ok=True)
            feats = torch.as_tensor(np.asarray(env.features, dtype=np.float32).reshape(1, -1))
            mask = torch.as_tensor(env.obs_mask, dtype=torch.float32)
            writer = imageio_ffmpeg.write_frames(out, (first.shape[1], first.shape[0]), fps=fps, macro_block_size=1)
            writer.send(None)
            for t in range(int(seconds / dt)):
                if t % every == 0:
                    frame = first if t == 0 else env.render(0, 320, 240)
                    writer.send(np.ascontiguousarray(np.asarray(frame, dtype=np.uint8)[..., :3]))
                step = env.step(self.controller.act(obs, feats, mask))
                obs = torch.as_tensor(step.obs)
            writer.close()
        except Exception as exc:  # rendering is a nicety: never fail a finished run over it
            warnings.warn(f"ppo: could not render the design ({type(exc).__name__}: {exc})", stacklevel=2)
            return None
        finally:
            env.close()
        return out

    def state_dict(self) -> dict[str, Any]:
        """The learner's state and, where the kept batch snapshots, its unfinished episodes (``episodes``)."""
        state = self.controller_state()
        if self.keep_episodes and self.env is not None and self._env_key is not None:
            batch = self.env.snapshot()
            if batch is not None:
                state["episodes"] = {"designs": self._env_key, "seed": self._env_seed, "age": self._env_age,
                                     "batch": batch, "learner": self.learner.episode_state()}
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`: with ``episodes``, the batch of those designs is rebuilt and
        restored, so the next :meth:`train` call on them continues its episodes.

        Raises:
            CorruptCheckpointError: For kept episodes that do not restore (damaged, or of another
                simulator or space), naming why.
        """
        self.load_controller_state(state)
        episodes = state.get("episodes")
        if self.keep_episodes and episodes is not None:
            self._restore_episodes(episodes)

    def controller_state(self) -> dict[str, Any]:
        """The learner's state (policy, optimizer, normalizers), without kept episodes."""
        return {"learner": self.learner.state_dict(), "config": asdict(self.config)}

    def load_controller_state(self, state: dict[str, Any]) -> None:
        self.learner.load_state_dict(state["learner"])
        self._close_env()

    def _restore_episodes(self, episodes: dict[str, Any]) -> None:
        from coopt_core.checkpoint import CorruptCheckpointError
        from coopt_core.errors import CooptError

        env = None
        try:
            key = episodes["designs"]
            designs = [self.ctx.space.from_json(d) for d in json.loads(key)]
            seed = int(episodes["seed"])
            env = self._make_batch(designs, seed)
            env.restore(episodes["batch"])
            self.learner.attach(env, episodes=episodes["learner"])
        except (CooptError, KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            if env is not None:
                env.close()
            raise CorruptCheckpointError(
                f"The checkpoint's unfinished episodes of trainer 'ppo' (trainer.keep_episodes=true) do not restore "
                f"into a batch of their designs on simulator '{self.ctx.simulator.name}': "
                f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}. The checkpoint is damaged, or was "
                "written by another simulator or space; resume it with the simulator that wrote it."
            ) from None
        self.env, self._env_key, self._env_seed, self._env_age = env, key, seed, int(episodes["age"])
