"""The device batch of ``mjwarp``: results stay torch tensors on the simulation's device.

A :class:`DeviceBatchEnv` declares its :attr:`~coopt_core.batch.DesignBatchEnv.device`, so a learner
on that device (PPO with ``trainer.device`` = ``sim.device``) hands it actions as tensors and keeps
observations, rewards and episode ends where they are: no copy through the host per step. Only the
returns, lengths and flags of the episodes that end are read back, once per step that ends any.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from coopt_core.batch import BatchStep, BatchWorker, ShardedDesignBatchEnv
from coopt_core.design_space import Design
from coopt_core.executor import InlineExecutor


class DeviceBatchEnv(ShardedDesignBatchEnv):
    """One :class:`~coopt_mjwarp.worker.MjwarpWorker` in this process, stepped through its device methods.

    Args:
        designs: All designs, in batch order.
        features: Their feature vectors.
        worker: The factory of the batch's one worker (a :class:`~coopt_mjwarp.worker.MjwarpWorkerFactory`).
        seed: Seed of the first reset.
    """

    def __init__(self, designs: Sequence[Design], features: Sequence[np.ndarray],
                 worker: Callable[[], BatchWorker], seed: int | None = None) -> None:
        super().__init__(designs, features, [worker], [slice(0, len(designs))], InlineExecutor(), seed)
        self._device: torch.device = self.executor.call_one(0, "torch_device", ())

    @property
    def device(self) -> torch.device:
        """The torch device of the Warp device the designs are simulated on."""
        return self._device

    def _reset(self, seed: int | None) -> Any:
        seed = self._seed if seed is None else seed
        return self.executor.call_one(0, "reset_device", (seed,))

    def _step(self, actions: Any) -> BatchStep:
        return self.executor.call_one(0, "step_device", (actions,))  # one shard: indices are the batch's
