"""Joint optimization of design and control (the thesis's algorithms 1-3), written once.

Each iteration samples ``designs_per_iter`` designs from the design distribution, trains the shared
design-conditioned controller on all of them at once (``trainer.train``), and -- after a warm-up
during which the distribution stays frozen -- moves the distribution toward the designs that did
well (``distribution.update``). A final phase trains the controller on the distribution's mode --
the shared controller by default, or a fresh one (``fresh_mode_controller``) where the shared
controller's gait is a local optimum for every design that fine-tuning on the mode does not leave.
Chapter 3 is this loop with PPO and a Gaussian mixture, chapter 4 with a transformer policy and an
autoregressive grammar distribution, chapter 5 with SAC and a Gibbs distribution.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.algorithms.evaluation import evaluate_final_design
from coopt_core.algorithms.leaderboard import Leaderboard
from coopt_core.errors import ConfigError

if TYPE_CHECKING:
    from coopt_core.distribution import DesignDistribution
    from coopt_core.run_context import RunContext
    from coopt_core.trainer import ControllerTrainer


class CoOptimization(Algorithm):
    """Design-conditioned RL with a learned design distribution.

    Args:
        total_steps: Environment-step budget of the whole run.
        steps_per_iter: Environment steps collected per iteration (over all designs of the batch).
        designs_per_iter: Designs sampled per iteration (algorithm 2's batch; 1 is algorithm 1).
        warmup_steps: Steps before the distribution starts to move.
        mode_steps: Final steps that train the controller on the distribution's mode only.
        fresh_mode_controller: Start the mode phase from a fresh controller instead of the shared one.
        eval_episodes: Episodes to score the final design.
        top_k: Number of best sampled designs kept.
    """

    progress_unit = "env steps"
    requires = ("trainer", "distribution")

    def __init__(
        self,
        total_steps: int,
        steps_per_iter: int,
        designs_per_iter: int = 8,
        warmup_steps: int = 0,
        mode_steps: int = 0,
        fresh_mode_controller: bool = False,
        eval_episodes: int = 5,
        top_k: int = 5,
    ) -> None:
        for key, value in {"total_steps": total_steps, "steps_per_iter": steps_per_iter,
                           "designs_per_iter": designs_per_iter}.items():
            if value < 1:
                raise ConfigError(f"algorithm.{key} must be >= 1; got {value}.")
        if warmup_steps < 0 or mode_steps < 0 or warmup_steps + mode_steps > total_steps:
            raise ConfigError(
                f"algorithm.warmup_steps ({warmup_steps}) and algorithm.mode_steps ({mode_steps}) must be "
                f">= 0 and together at most algorithm.total_steps ({total_steps})."
            )
        self.total_steps = int(total_steps)
        self.steps_per_iter = int(steps_per_iter)
        self.designs_per_iter = int(designs_per_iter)
        self.warmup_steps = int(warmup_steps)
        self.mode_steps = int(mode_steps)
        self.fresh_mode_controller = bool(fresh_mode_controller)
        self.controller_reset = False
        self.eval_episodes = int(eval_episodes)
        self.top_k = int(top_k)
        self.env_steps = 0

    def setup(self, ctx: RunContext) -> None:
        self.distribution: DesignDistribution = ctx.make("distribution", space=ctx.space)
        self.trainer: ControllerTrainer = ctx.make("trainer")
        self.trainer.setup(ctx)
        self.leaderboard = Leaderboard(ctx.space, self.top_k)

    def phase(self) -> str:
        """``"warmup"``, ``"coopt"`` or ``"mode"``."""
        if self.env_steps >= self.total_steps - self.mode_steps and self.mode_steps > 0:
            return "mode"
        return "warmup" if self.env_steps < self.warmup_steps else "coopt"

    def step(self, ctx: RunContext) -> dict[str, Any]:
        phase = self.phase()
        if phase == "mode":
            if self.fresh_mode_controller and not self.controller_reset:
                self.trainer.reset_controller()
                self.controller_reset = True
            designs = [self.distribution.mode()] * self.designs_per_iter
        else:
            designs, _ = self.distribution.sample(self.designs_per_iter, ctx.torch_gen)
        result = self.trainer.train(designs, self.steps_per_iter)
        self.env_steps += result.env_steps
        returns = np.asarray(result.design_returns, dtype=np.float64)
        finite = np.isfinite(returns)
        metrics: dict[str, Any] = {"phase": phase, "env_steps": self.env_steps, **result.episode_counts(),
                                   **result.metrics}
        if finite.any():
            metrics.update(return_mean=float(returns[finite].mean()), return_max=float(returns[finite].max()))
        metrics["sampled_returns"] = [float(r) if math.isfinite(r) else None for r in returns]
        metrics["unstable_episodes"] = sum(e.unstable for e in result.episodes)
        if phase != "mode":
            for design, ret in zip(designs, returns):
                self.leaderboard.add(design, float(ret))
        if phase == "coopt" and finite.sum() >= 1:
            kept = [d for d, ok in zip(designs, finite) if ok]
            metrics.update(self.distribution.update(kept, returns[finite].tolist()))
        if phase == "coopt":
            metrics.update(self.distribution.on_env_steps(self.env_steps))
        metrics["entropy"] = self.distribution.entropy()
        return metrics

    def progress(self) -> tuple[int, int]:
        return self.env_steps, self.total_steps

    def best_so_far(self) -> float | None:
        return self.leaderboard.best_score

    def state_dict(self) -> dict[str, Any]:
        return {
            "env_steps": self.env_steps,
            "controller_reset": self.controller_reset,
            "distribution": self.distribution.full_state(),
            "trainer": self.trainer.state_dict(),
            "leaderboard": self.leaderboard.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.env_steps = int(state["env_steps"])
        self.controller_reset = bool(state.get("controller_reset", False))
        self.distribution.load_full_state(state["distribution"])
        self.trainer.load_state_dict(state["trainer"])
        self.leaderboard.load_state_dict(state["leaderboard"])

    def result(self, ctx: RunContext) -> RunResult:
        mode = self.distribution.mode()
        score = self.trainer.evaluate(mode, self.eval_episodes, seed=ctx.seed)
        return RunResult(
            best_design=mode,
            best_score=score,
            score_name="return",
            top_designs=self.leaderboard.top(),
            extra={"distribution_entropy": self.distribution.entropy()},
        )

    def _evaluate(self, ctx: RunContext, episodes: int | None, seed: int | None) -> dict[str, Any]:
        return evaluate_final_design(self.trainer, ctx, self.distribution.mode(), episodes, seed, self.eval_episodes)

    def write_artifacts(self, ctx: RunContext, result: RunResult) -> None:
        self.render_best(ctx, self.trainer, result.best_design)
