"""The run context: everything an algorithm needs, built once by the runner."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from omegaconf import DictConfig

from coopt_core.design_space import DesignSpace
from coopt_core.simulator import Simulator
from coopt_core.task import Task

if TYPE_CHECKING:
    from coopt_core.registry import Registry


@dataclass
class RunContext:
    """Components and sources of randomness of one run.

    Attributes:
        cfg: The resolved run config.
        space: The design space.
        simulator: The simulator.
        task: The task.
        seed: The run's seed.
        np_rng: The run's numpy generator (the only numpy randomness algorithms may use).
        torch_gen: The run's torch generator.
        run_dir: The run directory.
        registry: The plugin registry, to build further components named in ``cfg``.
        device: The run's device (the resolved run-level ``device``; see :mod:`coopt_core.device`), which
            :meth:`make` passes to components that take a ``device`` and whose config leaves it null.
    """

    cfg: DictConfig
    space: DesignSpace
    simulator: Simulator
    task: Task
    seed: int
    np_rng: np.random.Generator
    torch_gen: torch.Generator
    run_dir: Path
    registry: Registry
    device: torch.device = field(default_factory=lambda: torch.device("cpu"))

    @property
    def render(self) -> bool:
        """Whether the run renders its best design at the end (the run-level ``render``, default true)."""
        return bool(self.cfg.get("render", True))

    def make(self, group: str, **extra: Any) -> Any:
        """Build the component that the config names in ``group`` (``distribution``, ``trainer``, ...).

        A component whose factory takes a ``device`` parameter gets the run's :attr:`device` there,
        unless its config sets one (``trainer.device=cpu``).

        Args:
            group: The config group, which is also the component type.
            **extra: Constructor arguments not in the config (e.g. ``space=``).
        """
        if group not in self.cfg or self.cfg[group] is None:
            from coopt_core.errors import ConfigError

            raise ConfigError(
                f"This run needs a '{group}' component but the config has none; add '+{group}=NAME' "
                f"(see 'coopt list')."
            )
        return self.registry.create_from_config(group, self.cfg[group], inherit={"device": str(self.device)},
                                                **extra)

    def next_seed(self) -> int:
        """A fresh seed drawn from :attr:`np_rng`."""
        return int(self.np_rng.integers(0, 2**31 - 1))
