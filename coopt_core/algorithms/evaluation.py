"""Re-evaluation of a finished run's final design with a trained controller (``coopt eval``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from coopt_core.design_space import Design
    from coopt_core.run_context import RunContext
    from coopt_core.trainer import ControllerTrainer


def evaluate_final_design(
    trainer: ControllerTrainer,
    ctx: RunContext,
    design: Design,
    episodes: int | None,
    seed: int | None,
    default_episodes: int,
) -> dict[str, Any]:
    """Mean return of ``trainer``'s controller on ``design``, with what was evaluated.

    Args:
        trainer: Holds the controller to evaluate.
        ctx: The run's context (space and seed).
        design: The final design.
        episodes: Episodes; None: ``default_episodes``.
        seed: Seed of the episodes; None: the run's seed (repeats the run's own final evaluation).
        default_episodes: The algorithm's ``eval_episodes``.

    Returns:
        ``best_score``, ``score_name``, ``best_design`` (JSON), ``episodes`` and ``seed``.
    """
    episodes = default_episodes if episodes is None else episodes
    seed = int(ctx.seed) if seed is None else seed
    score = trainer.evaluate(design, episodes, seed=seed)
    return {"best_score": score, "score_name": "return", "best_design": ctx.space.to_json(design),
            "episodes": episodes, "seed": seed}
