"""Batched stepping of many different robot designs, sharded over an :class:`~coopt_robot.executor.Executor`."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coopt_core.batch import BatchStep, DesignBatchEnv, EpisodeRecord, split
from coopt_robot.description import RobotDescription
from coopt_robot.executor import Executor
from coopt_robot.locomotion import LocomotionRunner, LocomotionTask, RigidShard
from coopt_robot.terrain import Terrain


class ShardWorker:
    """Steps a shard of designs with auto-reset and per-design episode bookkeeping (runs in a worker).

    Args:
        shard_factory: Builds the engine shard.
        robots: The shard's robots.
        task: The locomotion task.
        features: Their design features.
        seed: Seeds of the reset noise, one per robot.
        terrain: The batch's ground (None: the task's).
    """

    def __init__(self, shard_factory: Callable[[], RigidShard], robots: list[RobotDescription], task: LocomotionTask,
                 features: np.ndarray | None, seed: Sequence[int] | None, terrain: Terrain | None = None) -> None:
        self.runner = LocomotionRunner(shard_factory(), robots, task, features=features, seed=seed, terrain=terrain)
        k = len(robots)
        self.returns = np.zeros(k)
        self.lengths = np.zeros(k, dtype=np.int64)

    def layout(self) -> tuple[np.ndarray, np.ndarray]:
        """Observation and action sizes of each design."""
        return self.runner.obs_sizes.copy(), self.runner.n_act.copy()

    def reset(self, seeds: Sequence[int] | None) -> np.ndarray:
        """Reset all designs (reseeding each robot's reset noise when ``seeds`` are given)."""
        if seeds is not None:
            self.runner.seed_robots(seeds)
        self.returns[:] = 0
        self.lengths[:] = 0
        return self.runner.reset()

    def step(self, actions: np.ndarray) -> tuple:
        """One control step of every design; finished ones reset."""
        obs, reward, term, trunc, unstable = self.runner.step(actions)
        self.returns += reward
        self.lengths += 1
        done = term | trunc
        final = obs
        episodes: list[tuple[int, float, int, bool]] = []
        if done.any():
            idx = np.flatnonzero(done)
            final = obs.copy()
            episodes = [(int(i), float(self.returns[i]), int(self.lengths[i]), bool(unstable[i])) for i in idx]
            self.returns[idx] = 0
            self.lengths[idx] = 0
            fresh = self.runner.reset(idx)
            obs = obs.copy()
            obs[idx] = fresh[idx]
        return obs, reward, term, trunc, final, episodes

    def render(self, i: int, width: int, height: int) -> np.ndarray:
        """A frame of design ``i`` of this shard."""
        return self.runner.shard.render(i, width, height)

    def close(self) -> None:
        """Release the engine."""
        self.runner.shard.close()


@dataclass
class _WorkerFactory:
    """Picklable factory of a :class:`ShardWorker` (built inside the worker process)."""

    shard_factory: Callable[[], RigidShard]
    robots: list[RobotDescription]
    task: LocomotionTask
    features: np.ndarray | None
    seed: Sequence[int] | None
    terrain: Terrain | None = None

    def __call__(self) -> ShardWorker:
        return ShardWorker(self.shard_factory, self.robots, self.task, self.features, self.seed, self.terrain)


class RigidBatchEnv(DesignBatchEnv):
    """Steps ``n`` different designs at once on a rigid engine, sharded over an executor's workers.

    Observations and actions are padded to the largest design; ``obs_mask``/``act_mask`` mark the
    real entries. Finished episodes reset automatically and are reported in ``BatchStep.episodes``
    (with ``unstable=True`` where the simulation diverged).

    Args:
        shard_factory: Builds an engine shard (picklable for process executors).
        designs: The designs (as the space produces them).
        robots: Their robot descriptions.
        features: Their design features ``(n, d)``.
        task: The locomotion task.
        executor: Where the shards run.
        workers: Number of shards.
        seed: Seed of the first reset, and of the obstacles where the task resamples them
            (``task.terrain_for(seed)``; every shard shares that terrain).
    """

    def __init__(self, shard_factory: Callable[[], RigidShard], designs: Sequence[Any],
                 robots: Sequence[RobotDescription], features: np.ndarray, task: LocomotionTask,
                 executor: Executor, workers: int, seed: int | None = None) -> None:
        self.designs = list(designs)
        self.features = np.asarray(features, dtype=np.float32).reshape(len(self.designs), -1)
        self.task = task
        self.executor = executor
        self.slices = split(len(self.designs), workers)
        # one seed per design, not per shard: the numbers do not depend on the number of workers
        seeds = np.random.default_rng(seed).integers(0, 2**31 - 1, size=len(self.designs))
        feats = self.features if task.append_design else None
        self.terrain = task.terrain_for(seed)
        terrain = None if self.terrain is task.terrain_obj else self.terrain  # the task's travels with it
        executor.start([
            _WorkerFactory(shard_factory, list(robots[s]), task, None if feats is None else feats[s],
                           [int(sd) for sd in seeds[s]], terrain)
            for s in self.slices
        ])
        layouts = executor.call("layout", [()] * len(self.slices))
        obs_sizes = np.concatenate([lo[0] for lo in layouts])
        act_sizes = np.concatenate([lo[1] for lo in layouts])
        self.obs_mask = np.arange(obs_sizes.max())[None, :] < obs_sizes[:, None]
        self.act_mask = np.arange(act_sizes.max())[None, :] < act_sizes[:, None]
        self._seed = seed
        self._closed = False

    def _gather(self, parts: list[np.ndarray], width: int) -> np.ndarray:
        out = np.zeros((self.num_envs, width), dtype=np.float32)
        for s, part in zip(self.slices, parts):
            out[s, : part.shape[1]] = part
        return out

    def reset(self, seed: int | None = None) -> np.ndarray:
        seed = self._seed if seed is None else seed
        args = [(None if seed is None else [seed + 7919 * i for i in range(s.start, s.stop)],) for s in self.slices]
        return self._gather(self.executor.call("reset", args), self.obs_dim)

    def step(self, actions: np.ndarray) -> BatchStep:
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, self.act_dim):
            from coopt_core.errors import ConfigError

            raise ConfigError(f"Batch actions must have shape {(self.num_envs, self.act_dim)}; got {actions.shape}.")
        results = self.executor.call("step", [(actions[s],) for s in self.slices])
        obs = self._gather([r[0] for r in results], self.obs_dim)
        final = self._gather([r[4] for r in results], self.obs_dim)
        reward = np.concatenate([r[1] for r in results]).astype(np.float32)
        term = np.concatenate([r[2] for r in results])
        trunc = np.concatenate([r[3] for r in results])
        episodes = [EpisodeRecord(s.start + i, ret, length, unstable)
                    for s, r in zip(self.slices, results) for (i, ret, length, unstable) in r[5]]
        return BatchStep(obs, reward, term, trunc, final, episodes)

    def render(self, index: int, width: int = 320, height: int = 240) -> np.ndarray:
        """A frame of design ``index``."""
        for k, s in enumerate(self.slices):
            if s.start <= index < s.stop:
                return self.executor.call_one(k, "render", (index - s.start, width, height))
        raise IndexError(index)

    def close(self) -> None:
        if not self._closed:
            self.executor.close()
            self._closed = True
