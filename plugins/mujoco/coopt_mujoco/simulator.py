"""The ``mujoco`` simulator."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ClassVar

from coopt_robot.executor import Executor, InlineExecutor, free_cores
from coopt_robot.locomotion import RigidShard
from coopt_robot.simulator import RigidSimulator

from coopt_mujoco.rollout_shard import MujocoRolloutShard
from coopt_mujoco.shard import MujocoShard


class MujocoSimulator(RigidSimulator):
    """Articulated robots in MuJoCo: one model per design built through ``MjSpec`` (about a millisecond),
    frames from MuJoCo's offscreen renderer (``MUJOCO_GL=osmesa`` or ``egl`` when headless).

    Batches run with one of three executors: ``"rollout"`` (default: this process, every design
    stepped by ``mujoco.rollout`` on ``workers`` threads of MuJoCo's pool), ``"process"`` (``workers``
    local processes, each stepping its share of designs) or ``"inline"`` (this process, a Python loop).

    Args:
        workers: Threads or processes of a batch (None: the free cores).
        executor: ``"rollout"``, ``"process"`` or ``"inline"``.
        width: Frame width.
        height: Frame height.
    """

    name = "mujoco"
    executors: ClassVar[tuple[str, ...]] = ("rollout", "process", "inline")

    def __init__(self, workers: int | None = None, executor: str = "rollout", width: int = 320,
                 height: int = 240) -> None:
        super().__init__(workers=workers, executor=executor, width=width, height=height)

    def make_executor(self, n_designs: int) -> tuple[Executor, int, Callable[[], RigidShard]]:
        if self.executor == "rollout":
            threads = self.workers if self.workers is not None else free_cores()
            return InlineExecutor(), 1, functools.partial(MujocoRolloutShard, nthread=threads)
        return super().make_executor(n_designs)

    def shard_factory(self) -> Callable[[], RigidShard]:
        return MujocoShard
