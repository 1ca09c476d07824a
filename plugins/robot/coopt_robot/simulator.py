"""The common part of the rigid-body simulators (``mujoco``, ``pybullet``): envs and batches."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from coopt_core.design_space import Design, DesignSpace
from coopt_core.errors import ConfigError, IncompatibleComponentsError
from coopt_core.simulator import EpisodicSimulator
from coopt_core.task import Task
from coopt_robot.batch import RigidBatchEnv
from coopt_robot.executor import Executor, InlineExecutor, ProcessExecutor, free_cores
from coopt_robot.gym_env import RigidLocomotionEnv
from coopt_robot.locomotion import LocomotionTask, RigidShard
from coopt_robot.spaces import KIND, robot_of


class RigidSimulator(EpisodicSimulator):
    """Simulates ``"articulated"`` designs on a :class:`~coopt_robot.locomotion.LocomotionTask`.

    Args:
        workers: Worker processes of a batch; None uses the cores that are free now (no processes
            when that is 1).
        executor: ``"process"`` (local worker processes), ``"inline"`` (this process), or an
            engine-specific one listed in :attr:`executors`.
        width: Rendered frame width.
        height: Rendered frame height.
    """

    accepts: ClassVar[tuple[str, ...]] = (KIND,)
    executors: ClassVar[tuple[str, ...]] = ("process", "inline")

    def __init__(self, workers: int | None = None, executor: str = "process", width: int = 320,
                 height: int = 240) -> None:
        if workers is not None and int(workers) < 1:
            raise ConfigError(f"Simulator '{self.name}': workers must be >= 1 or null (auto); got {workers}.")
        if executor not in self.executors:
            from coopt_core.errors import did_you_mean

            options = ", ".join(f"'{e}'" for e in self.executors)
            raise ConfigError(
                f"Simulator '{self.name or type(self).__name__}': unknown executor '{executor}'."
                f"{did_you_mean(executor, self.executors)} Options: {options}."
            )
        self.workers = None if workers is None else int(workers)
        self.executor = executor
        self.width, self.height = int(width), int(height)

    def shard_factory(self) -> Callable[[], RigidShard]:
        """A picklable callable that builds this engine's shard."""
        raise NotImplementedError

    def _task(self, task: Task) -> LocomotionTask:
        if not isinstance(task, LocomotionTask):
            raise IncompatibleComponentsError(
                f"Simulator '{self.name}' runs locomotion tasks (coopt_robot.LocomotionTask and subclasses); "
                f"task '{task.name}' is a {type(task).__name__}."
            )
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

    def make_executor(self, n_designs: int) -> tuple[Executor, int, Callable[[], RigidShard]]:
        """The executor, number of shards and shard factory for a batch of ``n_designs``."""
        workers = self.workers if self.workers is not None else free_cores()
        workers = max(1, min(workers, n_designs))
        if self.executor == "inline":
            return InlineExecutor(), workers, self.shard_factory()
        if workers == 1:
            return InlineExecutor(), 1, self.shard_factory()
        return ProcessExecutor(), workers, self.shard_factory()

    def _make_batch(self, space: DesignSpace, designs: list[Design], task: Task, seed: int | None) -> RigidBatchEnv:
        t = self._task(task)
        robots = [robot_of(space, d) for d in designs]
        feats = np.stack([space.features(d) for d in designs])
        executor, workers, factory = self.make_executor(len(designs))
        return RigidBatchEnv(factory, designs, robots, feats, t, executor, workers, seed=seed)

    def describe(self) -> dict[str, Any]:
        """Settings, for run records."""
        return {"workers": self.workers, "executor": self.executor}
