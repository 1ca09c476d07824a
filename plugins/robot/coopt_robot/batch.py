"""The rigid engines' shard of a batch: a :class:`~coopt_core.batch.BatchWorker` over a :class:`RigidShard`."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from coopt_core.batch import BatchWorker, ShardStep
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionRunner, LocomotionTask, RigidShard
from coopt_robot.terrain import Terrain

RESET_SEED_STRIDE = 7919
"""Design ``i`` of a batch reset with seed ``s`` draws its reset noise from ``s + RESET_SEED_STRIDE * i``."""


class RigidWorker(BatchWorker):
    """``k`` designs of a batch stepped together by one engine shard (runs where the executor puts it).

    Args:
        shard: The engine's shard (unbuilt).
        robots: The shard's robots.
        task: The locomotion task.
        features: Their design features (appended to observations when ``task.append_design``).
        seeds: Seed of each robot's reset noise until the first seeded reset.
        terrain: The batch's ground (None: the task's).
        offset: Global index of the shard's first design.
    """

    def __init__(self, shard: RigidShard, robots: list[RobotDescription], task: LocomotionTask,
                 features: np.ndarray | None, seeds: Sequence[int] | None, terrain: Terrain | None = None,
                 offset: int = 0) -> None:
        self.runner = LocomotionRunner(shard, robots, task, features=features, seed=seeds, terrain=terrain)
        self.offset = int(offset)

    def _sizes(self) -> tuple[Sequence[int], Sequence[int]]:
        return self.runner.obs_sizes.copy(), self.runner.n_act.copy()

    def _reset(self, seed: int | None) -> np.ndarray:
        if seed is not None:
            k = len(self.runner.robots)
            self.runner.seed_robots([seed + RESET_SEED_STRIDE * (self.offset + j) for j in range(k)])
        return self.runner.reset()

    def _reset_some(self, indices: np.ndarray) -> np.ndarray:
        return self.runner.reset(indices)[indices]

    def _step(self, actions: np.ndarray) -> ShardStep:
        obs, reward, terminated, truncated, unstable = self.runner.step(actions)
        return ShardStep(obs, reward, terminated, truncated, unstable)

    def _render(self, index: int, width: int, height: int) -> np.ndarray | None:
        return self.runner.shard.render(index, width, height)

    def close(self) -> None:
        self.runner.shard.close()


@dataclass
class RigidWorkerFactory:
    """Picklable factory of a :class:`RigidWorker`, called where the shard runs.

    Attributes:
        shard_factory: Builds the engine shard (picklable for process and remote executors).
        robots: The shard's robots.
        task: The locomotion task.
        features: Their design features, or None.
        seeds: Initial reset-noise seeds, one per robot.
        terrain: The batch's ground (None: the task's, which travels with the task).
        offset: Global index of the shard's first design.
    """

    shard_factory: Callable[[], RigidShard]
    robots: list[RobotDescription]
    task: LocomotionTask
    features: np.ndarray | None
    seeds: list[int]
    terrain: Terrain | None
    offset: int

    def __call__(self) -> RigidWorker:
        return RigidWorker(self.shard_factory(), self.robots, self.task, self.features, self.seeds, self.terrain,
                           self.offset)
