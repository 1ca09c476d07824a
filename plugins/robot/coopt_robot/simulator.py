"""The common part of the rigid-body simulators (``mujoco``, ``pybullet``): envs and batches."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import numpy as np

from coopt_core.batch import BatchWorker
from coopt_core.design_space import Design, DesignSpace
from coopt_core.errors import IncompatibleComponentsError
from coopt_core.simulator import EpisodicSimulator
from coopt_core.task import Task
from coopt_robot.batch import RigidWorkerFactory
from coopt_robot.description import RobotDescription
from coopt_robot.gym_env import RigidLocomotionEnv
from coopt_robot.locomotion import LocomotionTask, RigidShard
from coopt_robot.spaces import KIND, ArticulatedSpace, BoundedArticulatedSpace, robot_of
from coopt_robot.terrain import Terrain


class RigidSimulator(EpisodicSimulator):
    """Simulates ``"articulated"`` designs on a :class:`~coopt_robot.locomotion.LocomotionTask`.

    A batch's shards are :class:`~coopt_robot.batch.RigidWorker` s, each stepping its designs in one
    engine shard (:meth:`shard_factory`).

    Args:
        workers: Shards of a batch (None: the cores that are free when it starts).
        executor: ``"process"`` (local worker processes), ``"inline"`` (this process), or an
            engine-specific one listed in :attr:`executors`.
        width: Rendered frame width.
        height: Rendered frame height.
    """

    accepts: ClassVar[tuple[str, ...]] = (KIND,)
    task_type: ClassVar[type[Task]] = LocomotionTask

    def __init__(self, workers: int | None = None, executor: str = "process", width: int = 320,
                 height: int = 240) -> None:
        super().__init__(executor=executor, workers=workers)
        self.width, self.height = int(width), int(height)

    def shard_factory(self) -> Callable[[], RigidShard]:
        """A picklable callable that builds this engine's shard for a batch."""
        raise NotImplementedError

    def worker_factory(self, robots: list[RobotDescription], task: LocomotionTask, features: np.ndarray | None,
                       seeds: list[int], terrain: Terrain | None, offset: int) -> Callable[[], BatchWorker]:
        """A picklable callable that builds one shard's worker where the shard runs (the arguments are
        :class:`~coopt_robot.batch.RigidWorkerFactory`'s); by default a :class:`~coopt_robot.batch.RigidWorker`
        around :meth:`shard_factory`'s shard."""
        return RigidWorkerFactory(self.shard_factory(), robots, task, features, seeds, terrain, offset)

    def _check_compatible(self, space: DesignSpace, task: Task | None) -> None:
        if not isinstance(space, ArticulatedSpace):
            raise IncompatibleComponentsError(
                f"Simulator '{self.name}' simulates articulated spaces whose designs compile to robots; space "
                f"'{space.name}' ({type(space).__name__}) has no to_robot(design) (coopt_robot.ArticulatedSpace)."
            )

    @staticmethod
    def _task(task: Task) -> LocomotionTask:
        assert isinstance(task, LocomotionTask)  # check_compatible has refused any other task
        return task

    def _export(self, space: DesignSpace, design: Design, directory: Path) -> list[Path]:
        """The design as MJCF (``robot.xml``) and URDF (``robot.urdf``), loadable by either engine."""
        from coopt_robot.mjcf import to_mjcf
        from coopt_robot.urdf import to_urdf

        robot = robot_of(space, design)
        directory.mkdir(parents=True, exist_ok=True)
        files = [directory / "robot.xml", directory / "robot.urdf"]
        files[0].write_text(to_mjcf(robot))
        files[1].write_text(to_urdf(robot))
        return files

    def _make_env(self, space: DesignSpace, design: Design, task: Task, seed: int | None,
                  render_mode: str | None = "rgb_array") -> gym.Env:
        t = self._task(task)
        return RigidLocomotionEnv(self.shard_factory(), robot_of(space, design), t, features=space.features(design),
                                  seed=seed, render_mode=render_mode, width=self.width, height=self.height)

    def _batch_workers(self, space: DesignSpace, designs: list[Design], task: Task, seed: int | None,
                       slices: list[slice]) -> list[Callable[[], BatchWorker]]:
        t = self._task(task)
        robots = [robot_of(space, d) for d in designs]
        feats = np.stack([space.features(d) for d in designs]).astype(np.float32) if t.append_design else None
        # one seed per design, not per shard: the numbers do not depend on the number of shards
        seeds = np.random.default_rng(seed).integers(0, 2**31 - 1, size=len(designs))
        terrain = t.terrain_for(seed)
        shared = None if terrain is t.terrain_obj else terrain  # the task's own terrain travels with the task
        return [self.worker_factory(robots[s], t, None if feats is None else feats[s], [int(v) for v in seeds[s]],
                                    shared, s.start) for s in slices]

    def _padded_sizes(self, space: DesignSpace, task: Task) -> tuple[int, int] | None:
        if not isinstance(space, BoundedArticulatedSpace):
            return None
        t = self._task(task)
        obs_dim, act_dim = space.padded_sizes()
        if t.height_scan:
            obs_dim += len(t.scan_points)
        if t.append_design:
            obs_dim += space.feature_dim
        return obs_dim, act_dim
