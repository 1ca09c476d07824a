"""The rigid engines' shard of a batch: a :class:`~coopt_core.batch.BatchWorker` over a :class:`RigidShard`.

A batch of an engine whose shard hands over its robots' states
(:meth:`~coopt_robot.locomotion.RigidShard.snapshot_robot`) snapshots
(:meth:`~coopt_core.batch.DesignBatchEnv.snapshot`): each robot's engine state, with the task's
bookkeeping of its episode (step count, potential, starting height, reset-noise generator) and the
last state it read; an engine may add the state of the whole shard, which restores into a batch
cut into the same shards.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from coopt_core.batch import BatchWorker, ShardStep, restore_array, snapshot_part
from coopt_core.errors import ConfigError
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionRunner, LocomotionTask, RigidShard
from coopt_robot.terrain import Terrain

RESET_SEED_STRIDE = 7919
"""Design ``i`` of a batch reset with seed ``s`` draws its reset noise from ``s + RESET_SEED_STRIDE * i``."""


_RUNNER_ARRAYS = ("h0", "potential", "steps", "last_terms")
"""Per-robot arrays of the locomotion runner that carry an episode from one step to the next."""


class RigidWorker(BatchWorker):
    """``k`` designs of a batch stepped together by one engine shard (runs where the executor puts it).

    An engine whose task math runs elsewhere (on a device) sets :attr:`runner_type` to its own
    :class:`~coopt_robot.locomotion.LocomotionRunner`.

    Args:
        shard: The engine's shard (unbuilt).
        robots: The shard's robots.
        task: The locomotion task.
        features: Their design features (appended to observations when ``task.append_design``).
        seeds: Seed of each robot's reset noise until the first seeded reset.
        terrain: The batch's ground (None: the task's).
        offset: Global index of the shard's first design.
    """

    runner_type: ClassVar[type[LocomotionRunner]] = LocomotionRunner

    def __init__(self, shard: RigidShard, robots: list[RobotDescription], task: LocomotionTask,
                 features: np.ndarray | None, seeds: Sequence[int] | None, terrain: Terrain | None = None,
                 offset: int = 0) -> None:
        self.runner = self.runner_type(shard, robots, task, features=features, seed=seeds, terrain=terrain)
        self.offset = int(offset)

    def _sizes(self) -> tuple[Sequence[int], Sequence[int]]:
        return self.runner.obs_sizes.copy(), self.runner.n_act.copy()

    def _reset(self, seed: int | None) -> np.ndarray:
        self._seed(seed)
        return self.runner.reset()

    def _seed(self, seed: int | None) -> None:
        """Seed each robot's reset noise from the batch's reset seed and its index in the batch."""
        if seed is not None:
            k = len(self.runner.robots)
            self.runner.seed_robots([seed + RESET_SEED_STRIDE * (self.offset + j) for j in range(k)])

    def _reset_some(self, indices: np.ndarray) -> np.ndarray:
        return self.runner.reset(indices)[indices]

    def _step(self, actions: np.ndarray) -> ShardStep:
        obs, reward, terminated, truncated, unstable = self.runner.step(actions)
        return ShardStep(obs, reward, terminated, truncated, unstable)

    def _render(self, index: int, width: int, height: int) -> np.ndarray | None:
        return self.runner.shard.render(index, width, height)

    def _snapshot(self) -> list[Any] | None:
        shard, runner = self.runner.shard, self.runner
        robots = [shard.snapshot_robot(i) for i in range(len(runner.robots))]
        if any(robot is None for robot in robots):
            return None
        state = {f.name: getattr(runner.state, f.name) for f in fields(runner.state) if f.name != "checked"}
        cut = np.array([self.offset, len(runner.robots)])  # which shard the robot was in
        whole = shard.snapshot_shard()
        return [{"engine_name": shard.engine, "robot": robots[i], "cut": cut,
                 **({"shard": whole} if i == 0 and whole is not None else {}),
                 "rng": runner.rngs[i].bit_generator.state,
                 **{name: getattr(runner, name)[i : i + 1].copy() for name in _RUNNER_ARRAYS},
                 "state": {name: arr[i : i + 1].copy() for name, arr in state.items()}}
                for i in range(len(runner.robots))]

    def _restore(self, snapshots: list[Any]) -> None:
        shard, runner = self.runner.shard, self.runner
        state = {f.name: getattr(runner.state, f.name) for f in fields(runner.state) if f.name != "checked"}
        for i, snap in enumerate(snapshots):
            what = f"robot {self.offset + i} ({shard.engine})"
            engine = snapshot_part(snap, "engine_name", str, what)
            if engine != shard.engine:
                raise ConfigError(f"The snapshot of {what} was taken with the {engine} engine; it restores only "
                                  "into a batch of that engine.")
            for name in _RUNNER_ARRAYS:
                restore_array(getattr(runner, name)[i : i + 1], snapshot_part(snap, name, np.ndarray, what), what)
            saved = snapshot_part(snap, "state", dict, what)
            for name, arr in state.items():
                restore_array(arr[i : i + 1], snapshot_part(saved, name, np.ndarray, what), what)
            try:
                runner.rngs[i].bit_generator.state = snapshot_part(snap, "rng", dict, what)
            except (TypeError, ValueError, KeyError) as exc:
                raise ConfigError(f"The snapshot of {what} holds a reset-noise state that does not fit: "
                                  f"{exc}") from None
            shard.restore_robot(i, snapshot_part(snap, "robot", dict, what))
        cut = [self.offset, len(runner.robots)]
        same_cut = all(np.array_equal(snapshot_part(snap, "cut", np.ndarray, "a robot"), cut) for snap in snapshots)
        if same_cut and snapshots and "shard" in snapshots[0]:
            shard.restore_shard(snapshot_part(snapshots[0], "shard", dict, f"a shard of the {shard.engine} engine"))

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
