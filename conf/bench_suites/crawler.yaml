# Chapter 5 at CPU scale: the soft crawler's co-optimization (SAC + Gibbs, thesis algorithm 3) at
# 12,000 env steps (about 49 CPU-minutes), the Gibbs schedule scaled to the budget (uniform for the
# first 20%, entropy down to 0 by 95%), against the expert's offset-sine gait swept over its phase. The
# top designs against the expert afterwards:
#   python bench/soft_fem/eval_top_designs.py OUT/crawler/soft_coopt/seed0 OUT/crawler/expert_gait/seed0
# Results: docs/soft_fem_results.md. A sweep job gets cores / COOPT_SWEEP_JOBS torch threads; the
# simulator's workers use the free cores.
description: Soft crawler, SAC + Gibbs co-optimization at 12,000 env steps vs the tuned expert gait.
budget: default
seeds: [0]
overrides: [progress=false]
evaluation: null
methods:
  soft_coopt:
    algorithm: soft_coopt
    overrides: [algorithm.total_steps=12000, algorithm.designs_per_iter=16, algorithm.steps_per_iter=320,
                distribution.decay_start=2400, distribution.decay_end=11400, trainer.learning_starts=1200,
                trainer.batch_size=512]
  # A phase sweep, not a training budget.
  expert_gait: {algorithm: expert_gait, equal_budget: false}
spaces:
  crawler:
    space: soft_crawler
