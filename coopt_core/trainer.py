"""Controller trainers: the RL (or SGD) learner that improves a controller on a set of designs.

The co-optimization loop of the thesis (algorithms 1-3) is written once in
:mod:`coopt_core.algorithms`; what differs between chapters -- PPO with a transformer policy, SAC
with an open-loop policy -- is a :class:`ControllerTrainer`.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from coopt_core.batch import EpisodeRecord
from coopt_core.design_space import Design

if TYPE_CHECKING:
    from coopt_core.controller import Controller
    from coopt_core.run_context import RunContext


@dataclass
class TrainResult:
    """What one call of :meth:`ControllerTrainer.train` did.

    Attributes:
        design_returns: Mean return of the episodes finished for each design (NaN where none finished).
        env_steps: Environment steps collected.
        episodes: Every finished episode.
        metrics: Losses and other scalars to log.
    """

    design_returns: np.ndarray
    env_steps: int
    episodes: list[EpisodeRecord] = field(default_factory=list)
    metrics: dict[str, float] = field(default_factory=dict)

    def episode_counts(self) -> dict[str, int]:
        """``{"episodes": n, "unstable_episodes": k}`` of the finished episodes, for the run's record (the
        run's summary gives the unstable share from them); empty for a trainer that reports no episodes."""
        if not self.episodes:
            return {}
        return {"episodes": len(self.episodes), "unstable_episodes": sum(e.unstable for e in self.episodes)}


class ControllerTrainer(abc.ABC):
    """Trains one design-conditioned controller on batches of designs.

    Lifecycle: :meth:`setup` once, then any number of :meth:`train` and :meth:`evaluate` calls.
    Everything random must come from ``ctx.np_rng`` / ``ctx.torch_gen`` so that a run resumed from a
    checkpoint ends where an uninterrupted one would.
    """

    name: str = ""
    controller: Controller
    config_class: ClassVar[type | None] = None
    """Optional dataclass of the trainer's parameters. Where set, its defaults are the only ones: the
    registry stores them as the config node ``schema/trainer/NAME`` that the trainer's YAML extends."""

    def setup(self, ctx: RunContext) -> None:
        """Build the controller and optimizer for ``ctx``'s space, simulator and task."""
        self.ctx = ctx
        self._setup(ctx)

    def train(self, designs: Sequence[Design], env_steps: int) -> TrainResult:
        """Collect about ``env_steps`` steps over ``designs`` (all at once) and update the controller."""
        if env_steps < 1 or not designs:
            raise ValueError("train needs at least one design and one step")
        return self._train([self.ctx.space.validate(d) for d in designs], int(env_steps))

    def evaluate(self, design: Design, episodes: int = 5, seed: int = 0) -> float:
        """Mean return of the (deterministic) controller on ``design`` over ``episodes`` episodes."""
        return float(self._evaluate(self.ctx.space.validate(design), int(episodes), int(seed)))

    def reset_controller(self) -> None:
        """Start again from a fresh controller (baselines train one controller per design)."""
        self._setup(self.ctx)

    @abc.abstractmethod
    def _setup(self, ctx: RunContext) -> None: ...

    @abc.abstractmethod
    def _train(self, designs: list[Design], env_steps: int) -> TrainResult: ...

    @abc.abstractmethod
    def _evaluate(self, design: Design, episodes: int, seed: int) -> float: ...

    @abc.abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Controller, optimizer and normalizer state (tensors and plain values only)."""

    @abc.abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""

    def controller_state(self) -> dict[str, Any]:
        """What :meth:`evaluate` and :meth:`render` need of the trained controller.

        Design searches keep it for their best design. Defaults to :meth:`state_dict`; trainers with
        large training-only state (a replay buffer) return less.
        """
        return self.state_dict()

    def load_controller_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`controller_state`."""
        self.load_state_dict(state)

    def render(self, design: Design, path: str, seconds: float = 5.0) -> str | None:
        """Write a video or frames of the controller on ``design``; None where the simulator cannot render."""
        return None
