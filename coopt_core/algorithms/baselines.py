"""Design-only baselines on the same interfaces as co-optimization, at equal env-step budgets."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.algorithms.design_search import SequentialDesignSearch
from coopt_core.algorithms.evaluation import evaluate_final_design
from coopt_core.errors import ConfigError

if TYPE_CHECKING:
    from coopt_core.design_space import Design
    from coopt_core.run_context import RunContext
    from coopt_core.trainer import ControllerTrainer


def _check_positive(**values: int) -> None:
    for key, value in values.items():
        if value < 1:
            raise ConfigError(f"algorithm.{key} must be >= 1; got {value}.")


class FixedDesign(Algorithm):
    """Train a controller for one fixed design (the space's default unless ``design`` is given).

    Args:
        total_steps: Environment-step budget.
        steps_per_iter: Steps per iteration.
        envs: Parallel copies of the design per iteration.
        design: The design as JSON, or the path of a JSON file holding one (e.g. another run's
            ``designs/best.json``); the default design if null.
        eval_episodes: Episodes to score the design at the end.
    """

    progress_unit = "env steps"
    requires = ("trainer",)

    def __init__(
        self,
        total_steps: int,
        steps_per_iter: int,
        envs: int = 8,
        design: Any = None,
        eval_episodes: int = 5,
    ) -> None:
        _check_positive(total_steps=total_steps, steps_per_iter=steps_per_iter, envs=envs)
        self.total_steps, self.steps_per_iter, self.envs = int(total_steps), int(steps_per_iter), int(envs)
        self.design_json = design
        self.eval_episodes = int(eval_episodes)
        self.env_steps = 0
        self.last_return = float("nan")

    def setup(self, ctx: RunContext) -> None:
        self.design = ctx.space.default() if self.design_json is None else ctx.space.read_design(self.design_json)
        self.trainer: ControllerTrainer = ctx.make("trainer")
        self.trainer.setup(ctx)

    def step(self, ctx: RunContext) -> dict[str, Any]:
        res = self.trainer.train([self.design] * self.envs, self.steps_per_iter)
        self.env_steps += res.env_steps
        returns = np.asarray(res.design_returns, dtype=np.float64)
        out: dict[str, Any] = {"env_steps": self.env_steps, **res.episode_counts(), **res.metrics}
        if np.isfinite(returns).any():
            self.last_return = float(np.nanmean(returns))
            out["return_mean"] = self.last_return
        return out

    def progress(self) -> tuple[int, int]:
        return self.env_steps, self.total_steps

    def best_so_far(self) -> float | None:
        return None if np.isnan(self.last_return) else self.last_return

    def state_dict(self) -> dict[str, Any]:
        return {"env_steps": self.env_steps, "last_return": self.last_return, "trainer": self.trainer.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.env_steps = int(state["env_steps"])
        self.last_return = float(state["last_return"])
        self.trainer.load_state_dict(state["trainer"])

    def result(self, ctx: RunContext) -> RunResult:
        score = self.trainer.evaluate(self.design, self.eval_episodes, seed=ctx.seed)
        return RunResult(best_design=self.design, best_score=score, top_designs=[(self.design, score)])

    def _evaluate(self, ctx: RunContext, episodes: int | None, seed: int | None) -> dict[str, Any]:
        return evaluate_final_design(self.trainer, ctx, self.design, episodes, seed, self.eval_episodes)

    def write_artifacts(self, ctx: RunContext, result: RunResult) -> None:
        self.render_best(ctx, self.trainer, self.design)


class RandomSearch(SequentialDesignSearch):
    """Sample designs from the space and train a fresh controller for each, splitting the budget.

    Args:
        total_steps: Environment-step budget of the whole search.
        num_designs: Designs to try; each gets ``total_steps / num_designs`` steps.
        steps_per_iter: Steps per iteration.
        envs: Parallel copies of the current design.
        eval_episodes: Episodes to score each design after its training.
        top_k: Number of best designs kept.
    """

    def _start(self, ctx: RunContext) -> None:
        self._rng = np.random.default_rng([ctx.seed, 0x5EA])

    def _ask(self) -> Design:
        return self.ctx.space.sample(1, self._rng)[0]

    def _tell(self, design: Design, score: float) -> None:
        pass
