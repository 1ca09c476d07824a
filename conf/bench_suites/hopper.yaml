# Chapter 3 on the Roboschool Hopper, level ground, 6M env steps per run (34-80 min of one core each):
# co-optimization against the default design trained with the same budget, 3 seeds; the per-design
# searches (10 designs, each its own controller for 600k steps) on seed 0. Results:
# docs/benchmarks.md and bench/rl/results/hopper_6m_coopt_vs_default/.
description: Hopper, level ground, 6M env steps; co-optimization vs the default design (3 seeds), per-design searches (seed 0).
budget: default
seeds: [0, 1, 2]
overrides: [threads=1, progress=false]
evaluation: {seed: 1000, episodes: 10}
methods:
  # GMM lr 0.3, frozen for the first 20% (until the shared controller hops), a component pruned every
  # 4% of the budget, the last 50% on the mode.
  coopt:
    algorithm: coopt
    overrides: [algorithm.warmup_steps=1200000, algorithm.mode_steps=3000000, distribution.prune_every=240000,
                distribution.lr=0.3]
  fixed_design: {algorithm: fixed_design}
  random_search: {algorithm: random_search, seeds: [0], overrides: [algorithm.num_designs=10]}
  bayesopt: {algorithm: bayesopt, seeds: [0], overrides: [algorithm.num_designs=10]}
spaces:
  hopper:
    overrides: [algorithm.total_steps=6000000]
