"""Design-only baselines: an outer optimizer proposes designs, each gets its own fresh controller.

The loop (budget split, one fresh controller per design, exact resume by replaying the history)
is the core's :class:`~coopt_core.algorithms.SequentialDesignSearch`, shared with ``random_search``;
this module adds the unit-box coordinates and the two optimizers. Both libraries are deterministic
given their seed and the same history, so replay reproduces them exactly.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, Any

import numpy as np

from coopt_core.algorithms.design_search import SequentialDesignSearch
from coopt_core.errors import ConfigError
from coopt_rl.gmm import box_bounds

if TYPE_CHECKING:
    from coopt_core.design_space import Design
    from coopt_core.run_context import RunContext


class UnitBoxSearch(SequentialDesignSearch):
    """A :class:`~coopt_core.algorithms.SequentialDesignSearch` whose optimizer works in the unit box
    ``[0, 1]^D`` of the space's bounds (subclasses implement ``_start_unit``, ``_ask_unit``, ``_tell_unit``).
    """

    @abc.abstractmethod
    def _start_unit(self, dim: int, x0: np.ndarray, seed: int) -> None:
        """Create the optimizer for ``dim`` parameters, started at ``x0`` (unit box)."""

    @abc.abstractmethod
    def _ask_unit(self) -> np.ndarray:
        """Next point to evaluate, in ``[0, 1]^dim``."""

    @abc.abstractmethod
    def _tell_unit(self, u: np.ndarray, score: float) -> None:
        """Report the score (higher is better) of the last asked point."""

    def _to_design(self, u: np.ndarray) -> Design:
        x = self.low + np.clip(u, 0.0, 1.0) * (self.high - self.low)
        return self.ctx.space.validate(np.clip(x, self.low, self.high))

    def _to_unit(self, design: Design) -> np.ndarray:
        return (np.asarray(design, dtype=np.float64) - self.low) / (self.high - self.low)

    def _start(self, ctx: RunContext) -> None:
        self.low, self.high = box_bounds(ctx.space)
        self._start_unit(self.low.size, self._to_unit(ctx.space.default()), int(ctx.seed))

    def _ask(self) -> Design:
        return self._to_design(self._ask_unit())

    def _tell(self, design: Design, score: float) -> None:
        self._tell_unit(self._to_unit(design), score)


class CMAES(UnitBoxSearch):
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

    def _start_unit(self, dim: int, x0: np.ndarray, seed: int) -> None:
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

    def _ask_unit(self) -> np.ndarray:
        if not self._queue:
            self._queue = [np.asarray(x, dtype=np.float64) for x in self.es.ask()]
        x = self._queue.pop(0)
        self._asked.append(x)
        return x[:1] if self._pad else x

    def _tell_unit(self, u: np.ndarray, score: float) -> None:
        self._scores.append(float(score))
        if len(self._scores) == len(self._asked) and not self._queue:
            self.es.tell(self._asked, [-s for s in self._scores])  # cma minimizes
            self._asked, self._scores = [], []


class BayesOpt(UnitBoxSearch):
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

    def _start_unit(self, dim: int, x0: np.ndarray, seed: int) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        sampler = optuna.samplers.GPSampler(seed=seed, n_startup_trials=self.startup_trials)
        self.study = optuna.create_study(direction="maximize", sampler=sampler)
        self.dim = dim
        self._trial: Any = None

    def _ask_unit(self) -> np.ndarray:
        self._trial = self.study.ask()
        return np.array([self._trial.suggest_float(f"x{i}", 0.0, 1.0) for i in range(self.dim)])

    def _tell_unit(self, u: np.ndarray, score: float) -> None:
        self.study.tell(self._trial, float(score))
        self._trial = None
