"""Design-only search: an outer optimizer proposes designs, each trained with its own controller.

:class:`SequentialDesignSearch` is the loop shared by every such baseline (random search here;
CMA-ES and Bayesian optimization in plugins): the budget ``total_steps`` is split evenly over
``num_designs`` proposals; each proposal trains a fresh controller (``trainer.reset_controller()``)
on ``envs`` copies of the design for its share, is scored by ``trainer.evaluate`` and told to the
optimizer. Subclasses implement the ask/tell optimizer. The trainer state of the best design so far
is kept (and checkpointed), so that the final pair is the best design *with its own controller*:
``coopt eval`` re-evaluates it on fresh episodes and the run renders it.

Resuming: an optimizer's own state is never pickled; it is rebuilt by ``_start`` and the recorded
(design, score) history is replayed through ask/tell, which reproduces it exactly for optimizers
that are deterministic given their seed and history.
"""

from __future__ import annotations

import abc
import copy
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.algorithms.evaluation import evaluate_final_design
from coopt_core.algorithms.leaderboard import Leaderboard
from coopt_core.errors import ConfigError

if TYPE_CHECKING:
    from coopt_core.design_space import Design
    from coopt_core.run_context import RunContext
    from coopt_core.trainer import ControllerTrainer


class SequentialDesignSearch(Algorithm):
    """Propose a design, train a controller for it, score it, repeat.

    Args:
        total_steps: Environment-step budget of the whole search (training steps; evaluation
            episodes are extra, as for every algorithm).
        num_designs: Designs to propose; each gets ``total_steps // num_designs`` steps.
        steps_per_iter: Steps per iteration (one checkpoint each).
        envs: Parallel copies of the current design.
        eval_episodes: Episodes scoring each design after its training.
        top_k: Number of best designs kept.
    """

    progress_unit = "env steps"
    requires = ("trainer",)

    def __init__(
        self,
        total_steps: int,
        num_designs: int,
        steps_per_iter: int,
        envs: int = 8,
        eval_episodes: int = 5,
        top_k: int = 5,
    ) -> None:
        for key, value in {"total_steps": total_steps, "num_designs": num_designs,
                           "steps_per_iter": steps_per_iter, "envs": envs, "eval_episodes": eval_episodes}.items():
            if int(value) < 1:
                raise ConfigError(f"algorithm.{key} must be >= 1; got {value}.")
        self.total_steps, self.num_designs = int(total_steps), int(num_designs)
        self.steps_per_iter, self.envs = int(steps_per_iter), int(envs)
        self.eval_episodes, self.top_k = int(eval_episodes), int(top_k)
        self.env_steps = 0
        self.design_steps = 0
        self.history: list[tuple[Any, float]] = []
        self.current: Design | None = None
        self.best_trainer_state: dict[str, Any] | None = None

    @property
    def steps_per_design(self) -> int:
        """Training budget of each proposed design's controller."""
        return max(1, self.total_steps // self.num_designs)

    # -- the optimizer ------------------------------------------------------------------------
    @abc.abstractmethod
    def _start(self, ctx: RunContext) -> None:
        """Create (or re-create, when resuming) the optimizer from ``ctx`` (space, seed)."""

    @abc.abstractmethod
    def _ask(self) -> Design:
        """The next design to evaluate."""

    @abc.abstractmethod
    def _tell(self, design: Design, score: float) -> None:
        """Report the score (higher is better, always finite) of the last asked design."""

    # -- Algorithm ----------------------------------------------------------------------------
    def setup(self, ctx: RunContext) -> None:
        self.ctx = ctx
        self._start(ctx)
        self.trainer: ControllerTrainer = ctx.make("trainer")
        self.trainer.setup(ctx)
        self.leaderboard = Leaderboard(ctx.space, self.top_k)
        self.current = self._ask()

    def _finite_score(self, score: float) -> float:
        # a design whose evaluation produced no return counts as the worst seen so far
        if math.isfinite(score):
            return score
        seen = [s for _, s in self.history if math.isfinite(s)]
        return (min(seen) - abs(min(seen)) - 1.0) if seen else -1e6

    def step(self, ctx: RunContext) -> dict[str, Any]:
        design = self.current
        steps = min(self.steps_per_iter, self.steps_per_design - self.design_steps)
        res = self.trainer.train([design] * self.envs, steps)
        self.env_steps += res.env_steps
        self.design_steps += res.env_steps
        out: dict[str, Any] = {"env_steps": self.env_steps, "design_index": len(self.history),
                               **res.episode_counts(), **res.metrics}
        rets = np.asarray(res.design_returns, dtype=np.float64)
        if np.isfinite(rets).any():
            out["return_mean"] = float(np.nanmean(rets))
        if self.design_steps >= self.steps_per_design:
            score = self.trainer.evaluate(design, self.eval_episodes, seed=ctx.seed)
            told = self._finite_score(score)
            self._tell(design, told)
            self.history.append((ctx.space.to_json(design), told))
            best_before = self.leaderboard.best_score
            self.leaderboard.add(design, score)
            if math.isfinite(score) and (best_before is None or score > best_before):
                self.best_trainer_state = copy.deepcopy(self.trainer.controller_state())
            out["design_score"] = score
            self.design_steps = 0
            if len(self.history) < self.num_designs:
                self.trainer.reset_controller()
                self.current = self._ask()
        return out

    def progress(self) -> tuple[int, int]:
        if len(self.history) >= self.num_designs:
            return self.total_steps, self.total_steps
        return min(self.env_steps, self.total_steps - 1), self.total_steps

    def best_so_far(self) -> float | None:
        return self.leaderboard.best_score

    def state_dict(self) -> dict[str, Any]:
        space = self.ctx.space
        return {
            "env_steps": self.env_steps,
            "design_steps": self.design_steps,
            "history": [[d, s] for d, s in self.history],
            "current": None if self.current is None else space.to_json(self.current),
            "leaderboard": self.leaderboard.state_dict(),
            "trainer": self.trainer.state_dict(),
            "best_trainer": self.best_trainer_state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        space = self.ctx.space
        self.env_steps = int(state["env_steps"])
        self.design_steps = int(state["design_steps"])
        self.history = [(d, float(s)) for d, s in state["history"]]
        self._start(self.ctx)  # replay the optimizer from scratch
        for design_json, score in self.history:
            self._ask()
            self._tell(space.from_json(design_json), score)
        if len(self.history) < self.num_designs:
            self._ask()
        self.current = None if state["current"] is None else space.from_json(state["current"])
        self.leaderboard.load_state_dict(state["leaderboard"])
        self.trainer.load_state_dict(state["trainer"])
        self.best_trainer_state = state.get("best_trainer")  # absent in checkpoints of older versions

    def result(self, ctx: RunContext) -> RunResult:
        top = self.leaderboard.top()
        if not top:
            raise ConfigError(f"'{self.name}' finished without scoring a design; raise algorithm.total_steps.")
        return RunResult(best_design=top[0][0], best_score=top[0][1], top_designs=top,
                         extra={"design_scores": [s for _, s in self.history]})

    def _with_best_controller(self) -> Design:
        """Load the best design's own controller into the trainer; return that design."""
        if self.best_trainer_state is None:
            raise ConfigError(
                f"This '{self.name}' run kept no controller of its best design (its checkpoint comes from an "
                "older version of coopt, or no design scored); its best score is in summary.json."
            )
        self.trainer.load_controller_state(copy.deepcopy(self.best_trainer_state))
        return self.leaderboard.top()[0][0]

    def _evaluate(self, ctx: RunContext, episodes: int | None, seed: int | None) -> dict[str, Any]:
        design = self._with_best_controller()
        return evaluate_final_design(self.trainer, ctx, design, episodes, seed, self.eval_episodes)

    def write_artifacts(self, ctx: RunContext, result: RunResult) -> None:
        if self.best_trainer_state is not None:
            self.render_best(ctx, self.trainer, self._with_best_controller())
