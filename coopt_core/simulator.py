"""Simulators: turn designs into something to evaluate.

Two modes cover the four systems of the thesis:

- :class:`EpisodicSimulator` builds a ``gymnasium.Env`` per design and batches of many different
  designs at once (:class:`~coopt_core.batch.DesignBatchEnv`), for RL-based co-optimization.
- :class:`DifferentiableSimulator` builds a torch module whose output is differentiable with
  respect to a (relaxed) design, for end-to-end training by SGD.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from coopt_core.design_space import Design, DesignSpace
from coopt_core.errors import ConfigError, IncompatibleComponentsError
from coopt_core.executor import EXECUTORS, Executor, InlineExecutor, executor_for
from coopt_core.task import Task

if TYPE_CHECKING:
    import gymnasium as gym
    import torch

    from coopt_core.batch import BatchWorker, DesignBatchEnv


class Simulator(abc.ABC):
    """Base class of all simulators.

    Attributes:
        accepts: The design kinds (see :attr:`DesignSpace.kind`) this simulator can simulate.
        tasks: Names of the tasks it implements; empty means any task.
        task_type: The class its tasks must be instances of (e.g. a task class with typed
            parameters the simulator reads); :class:`Task` accepts any.
        mode: ``"episodic"`` or ``"differentiable"``.
        name: The registered name (set by the registry).
    """

    accepts: ClassVar[tuple[str, ...]] = ()
    tasks: ClassVar[tuple[str, ...]] = ()
    task_type: ClassVar[type[Task]] = Task
    mode: ClassVar[str] = ""
    name: str = ""

    def check_compatible(self, space: DesignSpace, task: Task | None = None) -> None:
        """Raise :class:`IncompatibleComponentsError` unless this simulator can run ``space`` (and ``task``).

        Checks the space's kind against :attr:`accepts` and the task against :attr:`tasks` and
        :attr:`task_type`, then calls :meth:`_check_compatible`, where a simulator refuses what else
        it cannot simulate.
        """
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
        if task is not None and not isinstance(task, self.task_type):
            kind = f"{self.task_type.__module__.split('.')[0]}.{self.task_type.__name__}"
            raise IncompatibleComponentsError(
                f"Simulator '{self.name}' runs tasks of type {kind} (and subclasses); task '{task.name}' is a "
                f"{type(task).__name__}."
            )
        self._check_compatible(space, task)

    def export(self, space: DesignSpace, design: Design, directory: Path) -> list[Path]:
        """Write simulator-native files of a design (an MJCF or URDF model, a mesh) into ``directory``.

        Returns:
            The files written; none for simulators without a native format.
        """
        return self._export(space, space.validate(design), Path(directory))

    def _check_compatible(self, space: DesignSpace, task: Task | None) -> None:
        """Refuse a space of an accepted kind, or a task, that this simulator cannot run.

        Raise :class:`~coopt_core.errors.IncompatibleComponentsError` naming what is missing (e.g. a
        method the space lacks, a terrain the engine cannot model). The default accepts everything.
        """

    def _export(self, space: DesignSpace, design: Design, directory: Path) -> list[Path]:
        return []


class EpisodicSimulator(Simulator):
    """A simulator that runs episodes of designs under a controller.

    Batches of many designs (:meth:`make_batch`) are cut into shards, each stepped by a
    :class:`~coopt_core.batch.BatchWorker` on an executor. A simulator only has to build a
    ``gymnasium.Env`` per design (:meth:`_make_env`); one whose engine steps many designs at once
    supplies its own workers (:meth:`_batch_workers`).

    Args:
        executor: Where a batch's shards run: one of :attr:`executors` (``"inline"``: this process;
            ``"process"``: one local process per shard).
        workers: Shards of a batch (None: the cores free when the batch starts); 1 steps every design
            in this process, whatever the executor. The numbers do not depend on either.

    Attributes:
        executors: The executor names this simulator offers.
    """

    mode: ClassVar[str] = "episodic"
    executors: ClassVar[tuple[str, ...]] = tuple(EXECUTORS)
    executor: str = "inline"
    workers: int | None = None

    def __init__(self, executor: str = "inline", workers: int | None = None) -> None:
        label = f"Simulator '{self.name or type(self).__name__}'"
        if executor not in self.executors:
            from coopt_core.errors import did_you_mean

            options = ", ".join(f"'{e}'" for e in self.executors)
            raise ConfigError(
                f"{label}: unknown executor '{executor}' (sim.executor).{did_you_mean(executor, self.executors)} "
                f"Options: {options}."
            )
        if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
            raise ConfigError(f"{label}: sim.workers must be >= 1 or null (the free cores); got {workers!r}.")
        self.executor = executor
        self.workers = None if workers is None else int(workers)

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

        Args:
            space: The designs' space.
            designs: The designs, at least one.
            task: The task.
            seed: Seed of the envs and of the first reset.
        """
        self.check_compatible(space, task)
        designs = [space.validate(d) for d in designs]
        if not designs:
            raise ValueError("make_batch needs at least one design")
        return self._make_batch(space, designs, task, seed)

    def padded_sizes(self, space: DesignSpace, task: Task) -> tuple[int, int] | None:
        """Observation and action sizes that every batch of ``space`` on ``task`` fits in.

        A trainer with one policy for every design pads each batch to these sizes
        (:class:`~coopt_core.batch.PaddedBatchEnv`). None (the default) declares no bound: every
        design of the space then has the default design's sizes.
        """
        return self._padded_sizes(space, task)

    def batch_executor(self, n_designs: int) -> tuple[Executor, int]:
        """The executor and number of shards of a batch of ``n_designs`` (one shard: this process)."""
        if self.workers == 1 or n_designs == 1:
            return InlineExecutor(), 1
        executor = InlineExecutor() if self.executor == "inline" else executor_for(self.executor)
        wanted = self.workers if self.workers is not None else executor.default_workers()
        shards = max(1, min(wanted, n_designs))
        return (executor, shards) if shards > 1 else (InlineExecutor(), 1)

    @abc.abstractmethod
    def _make_env(self, space: DesignSpace, design: Design, task: Task, seed: int | None) -> gym.Env: ...

    def _make_batch(
        self, space: DesignSpace, designs: list[Design], task: Task, seed: int | None
    ) -> DesignBatchEnv:
        """The sharded batch of :meth:`_batch_workers` on :meth:`batch_executor`."""
        from coopt_core.batch import ShardedDesignBatchEnv, split

        executor, shards = self.batch_executor(len(designs))
        slices = split(len(designs), shards)
        workers = self._batch_workers(space, designs, task, seed, slices)
        return ShardedDesignBatchEnv(designs, [space.features(d) for d in designs], workers, slices, executor, seed)

    def _batch_workers(self, space: DesignSpace, designs: list[Design], task: Task, seed: int | None,
                       slices: list[slice]) -> list[Callable[[], BatchWorker]]:
        """One picklable factory per shard, called where the shard runs.

        The default steps the envs of :meth:`_make_env` (env ``i`` built with seed ``seed + i``)
        one after the other (:class:`~coopt_core.batch.EnvWorker`).
        """
        return [_EnvWorkerFactory(self, space, designs[s], s.start, task, seed) for s in slices]

    def _padded_sizes(self, space: DesignSpace, task: Task) -> tuple[int, int] | None:
        return None


@dataclass
class _EnvWorkerFactory:
    """Builds the :class:`~coopt_core.batch.EnvWorker` of designs ``offset:offset + len(designs)``."""

    simulator: EpisodicSimulator
    space: DesignSpace
    designs: list[Design]
    offset: int
    task: Task
    seed: int | None

    def __call__(self) -> BatchWorker:
        from coopt_core.batch import EnvWorker

        seed = self.seed
        envs = [self.simulator._make_env(self.space, d, self.task, None if seed is None else seed + self.offset + i)
                for i, d in enumerate(self.designs)]
        return EnvWorker(envs, self.offset)


class DifferentiableSimulator(Simulator):
    """A simulator whose outputs are differentiable torch functions of a relaxed design."""

    mode: ClassVar[str] = "differentiable"

    def make_model(self, space: DesignSpace, task: Task) -> torch.nn.Module:
        """Build the differentiable model of ``task`` over designs of ``space``."""
        self.check_compatible(space, task)
        return self._make_model(space, task)

    @abc.abstractmethod
    def _make_model(self, space: DesignSpace, task: Task) -> torch.nn.Module: ...
