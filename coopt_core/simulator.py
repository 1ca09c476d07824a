"""Simulators: turn designs into something to evaluate.

Two modes cover the four systems of the thesis:

- :class:`EpisodicSimulator` builds a ``gymnasium.Env`` per design and batches of many different
  designs at once (:class:`~coopt_core.batch.DesignBatchEnv`), for RL-based co-optimization.
- :class:`DifferentiableSimulator` builds a torch module whose output is differentiable with
  respect to a (relaxed) design, for end-to-end training by SGD.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from coopt_core.design_space import Design, DesignSpace
from coopt_core.errors import IncompatibleComponentsError
from coopt_core.task import Task

if TYPE_CHECKING:
    import gymnasium as gym
    import torch

    from coopt_core.batch import DesignBatchEnv, SerialDesignBatchEnv


class Simulator(abc.ABC):
    """Base class of all simulators.

    Attributes:
        accepts: The design kinds (see :attr:`DesignSpace.kind`) this simulator can simulate.
        tasks: Names of the tasks it implements; empty means any task.
        mode: ``"episodic"`` or ``"differentiable"``.
        name: The registered name (set by the registry).
    """

    accepts: ClassVar[tuple[str, ...]] = ()
    tasks: ClassVar[tuple[str, ...]] = ()
    mode: ClassVar[str] = ""
    name: str = ""

    def check_compatible(self, space: DesignSpace, task: Task | None = None) -> None:
        """Raise :class:`IncompatibleComponentsError` unless this simulator can run ``space`` (and ``task``)."""
        if space.kind not in self.accepts:
            raise IncompatibleComponentsError(
                f"Simulator '{self.name}' cannot simulate design space '{space.name}': it accepts "
                f"designs of kind {', '.join(repr(k) for k in self.accepts) or '(none)'}, and "
                f"'{space.name}' produces '{space.kind}' designs."
            )
        if task is not None and self.tasks and task.name not in self.tasks:
            from coopt_core.errors import did_you_mean

            raise IncompatibleComponentsError(
                f"Simulator '{self.name}' does not implement task '{task.name}'.{did_you_mean(task.name, self.tasks)} "
                f"Its tasks: {', '.join(repr(t) for t in self.tasks)}."
            )

    def export(self, space: DesignSpace, design: Design, directory: Path) -> list[Path]:
        """Write simulator-native files of a design (an MJCF or URDF model, a mesh) into ``directory``.

        Returns:
            The files written; none for simulators without a native format.
        """
        return self._export(space, space.validate(design), Path(directory))

    def _export(self, space: DesignSpace, design: Design, directory: Path) -> list[Path]:
        return []


class EpisodicSimulator(Simulator):
    """A simulator that runs episodes of designs under a controller."""

    mode: ClassVar[str] = "episodic"

    def make_env(self, space: DesignSpace, design: Design, task: Task, seed: int | None = None) -> gym.Env:
        """Build a ``gymnasium.Env`` simulating ``design`` on ``task``.

        Args:
            space: The design's space (it validates and encodes the design).
            design: The design to simulate.
            task: The task.
            seed: Seed for the environment's own randomness.
        """
        self.check_compatible(space, task)
        return self._make_env(space, space.validate(design), task, seed)

    def make_batch(
        self, space: DesignSpace, designs: Sequence[Design], task: Task, seed: int | None = None
    ) -> DesignBatchEnv:
        """Build a batched environment stepping many (possibly different) designs at once.

        The default steps one ``make_env`` per design in this process; simulators override
        ``_make_batch`` with something faster (worker processes, native batched rollouts).
        """
        self.check_compatible(space, task)
        designs = [space.validate(d) for d in designs]
        if not designs:
            raise ValueError("make_batch needs at least one design")
        return self._make_batch(space, designs, task, seed)

    @abc.abstractmethod
    def _make_env(self, space: DesignSpace, design: Design, task: Task, seed: int | None) -> gym.Env: ...

    def _make_batch(
        self, space: DesignSpace, designs: list[Design], task: Task, seed: int | None
    ) -> DesignBatchEnv:
        return self.serial_batch(0, len(designs), space, designs, task, seed)

    def serial_batch(self, start: int, stop: int, space: DesignSpace, designs: list[Design], task: Task,
                     seed: int | None) -> SerialDesignBatchEnv:
        """Designs ``start:stop`` of ``designs`` as envs stepped in this process.

        Env ``i`` (a global index) is built with seed ``seed + i``, so shards of a batch hold the
        same envs as the whole batch.
        """
        from coopt_core.batch import SerialDesignBatchEnv

        part = designs[start:stop]
        return SerialDesignBatchEnv(
            [self._make_env(space, d, task, None if seed is None else seed + start + i) for i, d in enumerate(part)],
            designs=part,
            features=[space.features(d) for d in part],
            seed=None if seed is None else seed + start,
        )

    def process_batch(self, space: DesignSpace, designs: list[Design], task: Task, seed: int | None,
                      workers: int | None) -> DesignBatchEnv:
        """``designs`` cut into ``workers`` shards, each stepped in its own local process.

        The numbers are those of the serial batch; for simulators whose envs are slow to step
        (milliseconds), where a process per core pays for its pipe round trip.

        Args:
            space: The design space.
            designs: Validated designs.
            task: The task.
            seed: Seed of the envs and of the first reset.
            workers: Processes (None: the cores free now); 1 (or a single design) steps in this process.
        """
        from coopt_core.batch import ShardedDesignBatchEnv
        from coopt_core.executor import ProcessExecutor
        from coopt_core.threads import free_cores

        n = min(len(designs), free_cores() if workers is None else int(workers))
        if n <= 1:
            return self.serial_batch(0, len(designs), space, designs, task, seed)
        return ShardedDesignBatchEnv(self.serial_batch, (space, designs, task, seed), designs,
                                     [space.features(d) for d in designs], ProcessExecutor(), n, seed)


class DifferentiableSimulator(Simulator):
    """A simulator whose outputs are differentiable torch functions of a relaxed design."""

    mode: ClassVar[str] = "differentiable"

    def make_model(self, space: DesignSpace, task: Task) -> torch.nn.Module:
        """Build the differentiable model of ``task`` over designs of ``space``."""
        self.check_compatible(space, task)
        return self._make_model(space, task)

    @abc.abstractmethod
    def _make_model(self, space: DesignSpace, task: Task) -> torch.nn.Module: ...
