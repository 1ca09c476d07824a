"""The ``mjwarp`` simulator."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ClassVar

import numpy as np
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask, RigidShard
from coopt_robot.simulator import RigidSimulator
from coopt_robot.terrain import Terrain

from coopt_core.batch import BatchWorker, DesignBatchEnv
from coopt_core.design_space import Design, DesignSpace
from coopt_core.task import Task


class MjwarpSimulator(RigidSimulator):
    """Articulated robots in MuJoCo Warp: a batch is one shard whose designs are grouped by structure,
    each group one batched model stepped with one ``mujoco_warp.step`` call per physics step.

    Models are the ``mujoco`` simulator's (same compiler, same solver and integrator settings); the
    locomotion task's observations, rewards, terminations and resets are computed on the device
    (:class:`~coopt_mjwarp.locomotion.DeviceLocomotion`). Single environments (``make_env``) use the
    CPU task code over the same engine. Frames come from MuJoCo's renderer.

    Args:
        device: ``"cpu"`` (Warp's CPU device), ``"cuda"`` / ``"cuda:N"`` (CUDA graphs per group) or
            ``"auto"`` (CUDA where Warp finds it); None: the run's ``device`` (CPU outside a run).
        width: Frame width.
        height: Frame height.
        workers: Unused (one shard holds the whole batch); kept for the ``sim`` group's common keys.
        executor: ``"inline"`` only: the batch lives in this process, next to its device.
        tensors: Batches return torch tensors on the device and take actions there
            (:class:`~coopt_mjwarp.batch.DeviceBatchEnv`, whose ``device`` a learner on that device
            reads: no copy through the host per step); False: numpy batches, as every simulator's;
            None: tensors on a CUDA device, numpy on the CPU.
    """

    name = "mjwarp"
    executors: ClassVar[tuple[str, ...]] = ("inline",)

    def __init__(self, device: str | None = None, width: int = 320, height: int = 240, workers: int | None = None,
                 executor: str = "inline", tensors: bool | None = None) -> None:
        super().__init__(workers=workers, executor=executor, width=width, height=height)
        from coopt_mjwarp.device import check_device

        self.device = check_device("cpu" if device is None else str(device))
        self.tensors = self.device.startswith("cuda") if tensors is None else bool(tensors)

    def shard_factory(self) -> Callable[[], RigidShard]:
        from coopt_mjwarp.shard import MjwarpShard  # MuJoCo Warp loads only when a model is built

        return functools.partial(MjwarpShard, device=self.device)

    def batch_executor(self, n_designs: int):  # type: ignore[no-untyped-def]
        from coopt_core.executor import InlineExecutor

        return InlineExecutor(), 1

    def _make_batch(self, space: DesignSpace, designs: list[Design], task: Task, seed: int | None) -> DesignBatchEnv:
        if not self.tensors:
            return super()._make_batch(space, designs, task, seed)
        from coopt_mjwarp.batch import DeviceBatchEnv

        (worker,) = self._batch_workers(space, designs, task, seed, [slice(0, len(designs))])
        return DeviceBatchEnv(designs, [space.features(d) for d in designs], worker, seed)

    def worker_factory(self, robots: list[RobotDescription], task: LocomotionTask, features: np.ndarray | None,
                       seeds: list[int], terrain: Terrain | None, offset: int) -> Callable[[], BatchWorker]:
        from coopt_mjwarp.worker import MjwarpWorkerFactory

        return MjwarpWorkerFactory(self.device, robots, task, features, seeds, terrain, offset)
