"""The batch worker of ``mjwarp``: the whole batch in one :class:`DeviceLocomotion` in this process.

It serves numpy batches (:class:`~coopt_core.batch.BatchWorker`'s ``reset`` and ``step``) and device
batches (:class:`~coopt_mjwarp.batch.DeviceBatchEnv`, through :meth:`MjwarpWorker.reset_device` and
:meth:`MjwarpWorker.step_device`), with the same bookkeeping on torch tensors.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from coopt_robot.batch import RigidWorker
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask
from coopt_robot.terrain import Terrain

from coopt_core.batch import BatchStep, EpisodeRecord, ShardStep, snapshot_part
from coopt_mjwarp.device import restore_tensor, tensor_snapshot
from coopt_mjwarp.locomotion import DeviceLocomotion
from coopt_mjwarp.shard import MjwarpShard

_DEVICE_TASK = ("t_h0", "t_potential", "t_steps")
"""Per-robot tensors of :class:`DeviceLocomotion` that carry an episode from one step to the next."""


class MjwarpWorker(RigidWorker):
    """``k`` designs stepped on one Warp device; hands numpy arrays, or tensors on the device, to the batch.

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

    _t_returns: torch.Tensor | None = None
    _t_lengths: torch.Tensor | None = None
    _on_device = False
    """Whether the device methods (not ``reset``/``step``) drive the episodes, and so hold the counters."""

    runner_type = DeviceLocomotion
    runner: DeviceLocomotion

    def __init__(self, device: str, robots: list[RobotDescription], task: LocomotionTask,
                 features: np.ndarray | None, seeds: Sequence[int] | None, terrain: Terrain | None = None,
                 offset: int = 0) -> None:
        super().__init__(MjwarpShard(device), robots, task, features, seeds, terrain, offset)

    def torch_device(self) -> torch.device:
        """The torch device of the Warp device (where :meth:`step_device` keeps its tensors)."""
        return self.runner.dev

    def reset_device(self, seed: int | None) -> torch.Tensor:
        """:meth:`reset` with the observations ``(k, width)`` float32 left on the device."""
        self.sizes()  # fresh counters of the numpy path, so either path may follow
        self._on_device = True
        self._seed(seed)
        k = len(self.runner.robots)
        self._t_returns = torch.zeros(k, dtype=torch.float64, device=self.runner.dev)
        self._t_lengths = torch.zeros(k, dtype=torch.long, device=self.runner.dev)
        return self.runner.reset_device()

    def step_device(self, actions: torch.Tensor) -> BatchStep:
        """:meth:`~coopt_core.batch.BatchWorker.step`'s bookkeeping on the device: a :class:`BatchStep` of
        tensors there. Only finished episodes' returns, lengths and flags are read back to the host,
        once per step that ends any."""
        if self._t_returns is None or self._t_lengths is None:
            raise RuntimeError("reset a device batch worker (reset_device) before stepping it")
        self._on_device = True
        obs, reward, terminated, truncated, unstable = self.runner.step_device(actions)
        finite_reward = torch.isfinite(reward)
        unstable = unstable | ~finite_reward | ~torch.isfinite(obs).all(1)
        reward = torch.where(finite_reward, reward, torch.zeros_like(reward))
        terminated = terminated | unstable
        truncated = truncated & ~terminated
        self._t_returns += reward
        self._t_lengths += 1
        done = torch.nonzero(terminated | truncated).reshape(-1)  # the one read back of every step
        final = obs
        episodes: list[EpisodeRecord] = []
        if done.numel():
            final = obs.clone()
            final[done] = torch.nan_to_num(obs[done])
            rows = torch.stack([done.double(), self._t_returns[done], self._t_lengths[done].double(),
                                unstable[done].double()], 1).tolist()
            episodes = [EpisodeRecord(int(i), float(r), int(n), bool(u)) for i, r, n, u in rows]
            self._t_returns[done] = 0.0
            self._t_lengths[done] = 0
            idx = np.array([int(row[0]) for row in rows], dtype=np.int64)
            obs = obs.clone()
            obs[done] = self.runner.reset_device(idx)[done]
        return BatchStep(obs, reward.to(torch.float32), terminated, truncated, final, episodes)

    # -- the numpy path --------------------------------------------------------------------------
    def _reset(self, seed: int | None) -> np.ndarray:
        self._on_device = False
        return super()._reset(seed)

    def _step(self, actions: np.ndarray) -> ShardStep:
        self._on_device = False
        return super()._step(actions)

    # -- snapshots (either path) -------------------------------------------------------------------
    def snapshot(self) -> list[dict[str, Any]] | None:
        if self._on_device and self._t_returns is not None and self._t_lengths is not None:
            self._returns, self._lengths = tensor_snapshot(self._t_returns), tensor_snapshot(self._t_lengths)
        return super().snapshot()

    def restore(self, snapshots: list[dict[str, Any]]) -> None:
        super().restore(snapshots)  # the numpy path's counters; the device path's follow
        self._t_returns = torch.as_tensor(self._returns, dtype=torch.float64, device=self.runner.dev)
        self._t_lengths = torch.as_tensor(self._lengths, dtype=torch.long, device=self.runner.dev)

    def _snapshot(self) -> list[Any] | None:
        robots = super()._snapshot()
        if robots is None:
            return None
        for i, snap in enumerate(robots):
            snap["device_task"] = {name: tensor_snapshot(getattr(self.runner, name)[i : i + 1])
                                   for name in _DEVICE_TASK}
        return robots

    def _restore(self, snapshots: list[Any]) -> None:
        super()._restore(snapshots)
        for i, snap in enumerate(snapshots):
            what = f"robot {self.offset + i} (mjwarp)"
            saved = snapshot_part(snap, "device_task", dict, what)
            for name in _DEVICE_TASK:
                value = snapshot_part(saved, name, np.ndarray, what)
                restore_tensor(getattr(self.runner, name)[i : i + 1], value, what)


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
