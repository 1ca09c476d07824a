"""Design-only baselines: an outer optimizer proposes designs, each gets its own fresh controller.

:class:`SequentialDesignSearch` is the shared loop (as the core's ``random_search``, but with an
ask/tell optimizer): the budget ``total_steps`` is split evenly over ``num_designs`` proposals; each
proposal trains a new controller (``trainer.reset_controller()``) on ``envs`` copies of the design
for its share, is scored by ``trainer.evaluate`` and told to the optimizer. Optimizers work in the
unit box ``[0, 1]^D`` of the space's bounds.

Resuming: the optimizer's own state is never pickled; it is rebuilt from its seed and the recorded
(design, score) history is replayed through ask/tell, which reproduces it exactly because both
libraries are deterministic given their seed and the same history.
"""

from __future__ import annotations

import abc
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.algorithms.leaderboard import Leaderboard
from coopt_core.errors import ConfigError
from coopt_rl.gmm import box_bounds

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
        self.current: np.ndarray | None = None

    @property
    def steps_per_design(self) -> int:
        """Training budget of each proposed design's controller."""
        return max(1, self.total_steps // self.num_designs)

    # -- optimizer interface (unit-box coordinates) ---------------------------------------------
    @abc.abstractmethod
    def _start(self, dim: int, x0: np.ndarray, seed: int) -> None:
        """Create the optimizer for ``dim`` parameters, started at ``x0`` (unit box)."""

    @abc.abstractmethod
    def _ask(self) -> np.ndarray:
        """Next point to evaluate, in ``[0, 1]^dim``."""

    @abc.abstractmethod
    def _tell(self, u: np.ndarray, score: float) -> None:
        """Report the score (higher is better) of the last asked point."""

    # -- coordinates ----------------------------------------------------------------------------
    def _to_design(self, u: np.ndarray) -> Design:
        x = self.low + np.clip(u, 0.0, 1.0) * (self.high - self.low)
        return self.space.validate(np.clip(x, self.low, self.high))

    def _to_unit(self, design: Design) -> np.ndarray:
        return (np.asarray(design, dtype=np.float64) - self.low) / (self.high - self.low)

    # -- Algorithm ------------------------------------------------------------------------------
    def setup(self, ctx: RunContext) -> None:
        self.space = ctx.space
        self.low, self.high = box_bounds(ctx.space)
        self.seed = int(ctx.seed)
        self._start(self.low.size, self._to_unit(ctx.space.default()), self.seed)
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
        assert self.current is not None
        design = self._to_design(self.current)
        steps = min(self.steps_per_iter, self.steps_per_design - self.design_steps)
        res = self.trainer.train([design] * self.envs, steps)
        self.env_steps += res.env_steps
        self.design_steps += res.env_steps
        out: dict[str, Any] = {"env_steps": self.env_steps, "design_index": len(self.history), **res.metrics}
        rets = np.asarray(res.design_returns, dtype=np.float64)
        if np.isfinite(rets).any():
            out["return_mean"] = float(np.nanmean(rets))
        if self.design_steps >= self.steps_per_design:
            score = self.trainer.evaluate(design, self.eval_episodes, seed=ctx.seed)
            told = self._finite_score(score)
            self._tell(self.current, told)
            self.history.append((ctx.space.to_json(design), told))
            self.leaderboard.add(design, score)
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
        return {
            "env_steps": self.env_steps,
            "design_steps": self.design_steps,
            "history": [[d, s] for d, s in self.history],
            "current": None if self.current is None else self.current.tolist(),
            "leaderboard": self.leaderboard.state_dict(),
            "trainer": self.trainer.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.env_steps = int(state["env_steps"])
        self.design_steps = int(state["design_steps"])
        self.history = [(d, float(s)) for d, s in state["history"]]
        # replay the optimizer from scratch (setup already asked once: that was the first point)
        self._start(self.low.size, self._to_unit(self.space.default()), self.seed)
        for design_json, score in self.history:
            self._ask()
            self._tell(self._to_unit(self.space.from_json(design_json)), score)
        self._ask()
        self.current = None if state["current"] is None else np.asarray(state["current"], dtype=np.float64)
        self.leaderboard.load_state_dict(state["leaderboard"])
        self.trainer.load_state_dict(state["trainer"])

    def result(self, ctx: RunContext) -> RunResult:
        top = self.leaderboard.top()
        if not top:
            raise ConfigError(f"'{self.name}' finished without scoring a design; raise algorithm.total_steps.")
        return RunResult(best_design=top[0][0], best_score=top[0][1], top_designs=top,
                         extra={"design_scores": [s for _, s in self.history]})


class CMAES(SequentialDesignSearch):
    """CMA-ES over designs (the ``cma`` package), started at the default design.

    Args:
        sigma0: Initial step size in unit-box coordinates (0.3 covers most of the box).
        popsize: Population size per CMA-ES generation (null: CMA-ES's default ``4 + 3 ln D``).
        **kwargs: See :class:`SequentialDesignSearch`.
    """

    def __init__(self, total_steps: int, num_designs: int, steps_per_iter: int, envs: int = 8,
                 eval_episodes: int = 5, top_k: int = 5, sigma0: float = 0.3, popsize: int | None = None) -> None:
        super().__init__(total_steps, num_designs, steps_per_iter, envs, eval_episodes, top_k)
        if not 0 < sigma0 <= 1:
            raise ConfigError(f"algorithm.sigma0 must be in (0, 1] (unit-box coordinates); got {sigma0}.")
        if popsize is not None and popsize < 2:
            raise ConfigError(f"algorithm.popsize must be >= 2 or null; got {popsize}.")
        self.sigma0, self.popsize = float(sigma0), popsize

    def _start(self, dim: int, x0: np.ndarray, seed: int) -> None:
        import cma

        rng = np.random.default_rng(seed)
        opts = {"bounds": [0.0, 1.0], "verbose": -9, "seed": float("nan"),
                "randn": lambda *shape: rng.standard_normal(shape)}
        if self.popsize:
            opts["popsize"] = int(self.popsize)
        # cma wants at least 2 dimensions; a 1-D space gets a dummy coordinate that is ignored
        self._pad = dim == 1
        self.es = cma.CMAEvolutionStrategy(np.append(x0, 0.5) if self._pad else x0, self.sigma0, opts)
        self._queue: list[np.ndarray] = []
        self._asked: list[np.ndarray] = []
        self._scores: list[float] = []

    def _ask(self) -> np.ndarray:
        if not self._queue:
            self._queue = [np.asarray(x, dtype=np.float64) for x in self.es.ask()]
        x = self._queue.pop(0)
        self._asked.append(x)
        return x[:1] if self._pad else x

    def _tell(self, u: np.ndarray, score: float) -> None:
        self._scores.append(float(score))
        if len(self._scores) == len(self._asked) and not self._queue:
            self.es.tell(self._asked, [-s for s in self._scores])  # cma minimizes
            self._asked, self._scores = [], []


class BayesOpt(SequentialDesignSearch):
    """Bayesian optimization over designs with Optuna's Gaussian-process sampler.

    The first ``startup_trials`` designs are quasi-random (Optuna's default); then a GP with a
    Matern-5/2 kernel and log expected improvement proposes each design.

    Args:
        startup_trials: Random designs before the GP takes over.
        **kwargs: See :class:`SequentialDesignSearch`.
    """

    def __init__(self, total_steps: int, num_designs: int, steps_per_iter: int, envs: int = 8,
                 eval_episodes: int = 5, top_k: int = 5, startup_trials: int = 3) -> None:
        super().__init__(total_steps, num_designs, steps_per_iter, envs, eval_episodes, top_k)
        if startup_trials < 1:
            raise ConfigError(f"algorithm.startup_trials must be >= 1; got {startup_trials}.")
        self.startup_trials = int(startup_trials)

    def _start(self, dim: int, x0: np.ndarray, seed: int) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        sampler = optuna.samplers.GPSampler(seed=seed, n_startup_trials=self.startup_trials)
        self.study = optuna.create_study(direction="maximize", sampler=sampler)
        self.dim = dim
        self._trial: Any = None

    def _ask(self) -> np.ndarray:
        self._trial = self.study.ask()
        return np.array([self._trial.suggest_float(f"x{i}", 0.0, 1.0) for i in range(self.dim)])

    def _tell(self, u: np.ndarray, score: float) -> None:
        self.study.tell(self._trial, float(score))
        self._trial = None
