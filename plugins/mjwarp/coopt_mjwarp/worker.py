"""The batch worker of ``mjwarp``: the whole batch in one :class:`DeviceLocomotion` in this process."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from coopt_robot.batch import RESET_SEED_STRIDE
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask
from coopt_robot.terrain import Terrain

from coopt_core.batch import BatchWorker, ShardStep
from coopt_mjwarp.locomotion import DeviceLocomotion
from coopt_mjwarp.shard import MjwarpShard


class MjwarpWorker(BatchWorker):
    """``k`` designs stepped on one Warp device; hands numpy arrays to the batch (and so to the trainer).

    Reset seeds follow :class:`coopt_robot.batch.RigidWorker`'s, so a batch resets its designs to the
    same poses as the ``mujoco`` simulator's batches.

    Args:
        device: Warp device name.
        robots: The designs' robots.
        task: The locomotion task.
        features: Design features (appended to observations when ``task.append_design``), or None.
        seeds: Seed of each robot's reset noise until the first seeded reset.
        terrain: The batch's ground (None: the task's).
        offset: Global index of the first design.
    """

    def __init__(self, device: str, robots: list[RobotDescription], task: LocomotionTask,
                 features: np.ndarray | None, seeds: Sequence[int] | None, terrain: Terrain | None = None,
                 offset: int = 0) -> None:
        self.runner = DeviceLocomotion(MjwarpShard(device), robots, task, features=features, seed=seeds,
                                       terrain=terrain)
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
class MjwarpWorkerFactory:
    """Builds the :class:`MjwarpWorker` of a batch (see its arguments)."""

    device: str
    robots: list[RobotDescription]
    task: LocomotionTask
    features: np.ndarray | None
    seeds: list[int]
    terrain: Terrain | None
    offset: int

    def __call__(self) -> MjwarpWorker:
        return MjwarpWorker(self.device, self.robots, self.task, self.features, self.seeds, self.terrain, self.offset)
