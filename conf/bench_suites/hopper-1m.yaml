# Chapter 3 at CPU scale: the Roboschool Hopper on level ground, 1M env steps per run, 3 seeds of
# co-optimization, the default design, random designs and Bayesian optimization (10 designs, one fresh
# controller each); about 35 min on 2 cores. Results: docs/rl_results.md#smaller-budgets.
description: Hopper, level ground, 1M env steps, 3 seeds of four methods.
budget: default
seeds: [0, 1, 2]
overrides: [threads=1, progress=false]
evaluation: {seed: 1000, episodes: 10}
methods:
  coopt:
    algorithm: coopt
    overrides: [algorithm.warmup_steps=100000, algorithm.mode_steps=100000, distribution.prune_every=150000]
  fixed_design: {algorithm: fixed_design}
  random_search: {algorithm: random_search, overrides: [algorithm.num_designs=10]}
  bayesopt: {algorithm: bayesopt, overrides: [algorithm.num_designs=10]}
spaces:
  hopper:
    overrides: [algorithm.total_steps=1000000]
