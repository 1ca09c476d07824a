"""Algorithms: the outer optimization loops, driven iteration by iteration by the runner."""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from coopt_core.design_space import Design
from coopt_core.errors import ConfigError

if TYPE_CHECKING:
    from coopt_core.run_context import RunContext
    from coopt_core.trainer import ControllerTrainer


@dataclass
class RunResult:
    """The outcome of a run.

    Attributes:
        best_design: The final design (e.g. the distribution's mode).
        best_score: Its score (higher is better; for losses, the negated loss or a stated metric).
        score_name: What the score measures, e.g. ``"return"`` or ``"-rmse"``.
        top_designs: ``(design, score)`` pairs, best first.
        extra: Further JSON-compatible results to put in ``summary.json``.
    """

    best_design: Design
    best_score: float
    score_name: str = "return"
    top_designs: list[tuple[Design, float]] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


class Algorithm(abc.ABC):
    """An optimization loop over designs (and controllers) in resumable iterations.

    The runner calls :meth:`setup`, optionally :meth:`load_state_dict` (resume), then
    :meth:`step` until :attr:`finished`, checkpointing :meth:`state_dict` between steps, and finally
    :meth:`result` and :meth:`write_artifacts`. An iteration must be a pure function of the state
    so that a resumed run ends exactly where an uninterrupted one would.

    Attributes:
        progress_unit: What :meth:`progress` counts (``"env steps"``, ``"iterations"``).
        name: The registered name (set by the registry).
    """

    progress_unit: str = "iterations"
    name: str = ""
    requires: ClassVar[tuple[str, ...]] = ()
    """Config groups this algorithm builds components from (e.g. ``("trainer", "distribution")``)."""
    plotted_metrics: ClassVar[tuple[str, ...]] = ()
    """Metrics that ``plots/metrics.png`` draws first (the default: returns, losses, entropy)."""

    @abc.abstractmethod
    def setup(self, ctx: RunContext) -> None:
        """Build components (distribution, trainer, ...) from ``ctx``."""

    @abc.abstractmethod
    def step(self, ctx: RunContext) -> dict[str, Any]:
        """Run one iteration; return its metrics (scalars, or short lists such as sampled returns)."""

    @abc.abstractmethod
    def progress(self) -> tuple[int, int]:
        """``(done, total)`` in :attr:`progress_unit`."""

    @property
    def finished(self) -> bool:
        """Whether the budget is spent."""
        done, total = self.progress()
        return done >= total

    @abc.abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume (tensors and plain values only)."""

    @abc.abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""

    @abc.abstractmethod
    def result(self, ctx: RunContext) -> RunResult:
        """The run's final design and score."""

    def evaluate(self, ctx: RunContext, episodes: int | None = None, seed: int | None = None) -> dict[str, Any]:
        """Re-evaluate the final design and controller (``coopt eval``).

        Args:
            ctx: The finished run's context.
            episodes: Episodes to average over; None: the algorithm's own ``eval_episodes``.
            seed: Seed of the evaluation episodes; None: the run's seed, which repeats the run's own
                final evaluation. A fresh seed measures the final pair without the selection bias
                of a best-of-N score.

        Returns:
            JSON-compatible results, at least ``best_score`` and ``score_name``.

        Raises:
            ConfigError: ``episodes`` below 1, ``seed`` negative, or either given to an algorithm
                that does not evaluate in episodes.
        """
        if episodes is not None and int(episodes) < 1:
            raise ConfigError(f"Evaluation episodes must be >= 1; got {episodes}.")
        if seed is not None and int(seed) < 0:
            raise ConfigError(f"An evaluation seed must be >= 0; got {seed}.")
        return self._evaluate(ctx, None if episodes is None else int(episodes), None if seed is None else int(seed))

    def _evaluate(self, ctx: RunContext, episodes: int | None, seed: int | None) -> dict[str, Any]:
        """:meth:`evaluate` after validation; by default the score of :meth:`result`."""
        if episodes is not None or seed is not None:
            raise ConfigError(
                f"Algorithm '{self.name}' does not evaluate in episodes, so evaluation episodes and seeds "
                "do not apply to it; run 'coopt eval RUN_DIR' without --episodes and --seed."
            )
        res = self.result(ctx)
        return {"best_score": res.best_score, "score_name": res.score_name}

    def write_artifacts(self, ctx: RunContext, result: RunResult) -> None:
        """Write plugin-specific files (plots, renderings, exports) into ``ctx.run_dir``."""

    @staticmethod
    def render_best(ctx: RunContext, trainer: ControllerTrainer, design: Design) -> str | None:
        """Render ``trainer``'s controller on ``design`` into ``designs/best.*`` (what the simulator
        renders: a video or frames); None where it cannot, or where the run says ``render=false``."""
        if not ctx.render:
            return None
        return trainer.render(design, str(ctx.run_dir / "designs" / "best"))

    def best_so_far(self) -> float | None:
        """The best score seen so far, for the progress bar."""
        return None
