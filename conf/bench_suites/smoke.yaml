# Every installed design space with every algorithm whose components accept it (the checks a run
# makes before its first iteration), one seed each at budget=smoke. `coopt bench smoke --dry-run`
# lists the runs; docs/bench.md gives its runtime and the part the tests run.
description: Every installed design space with every applicable algorithm, one seed, budget=smoke.
budget: smoke
seeds: [0]
overrides: [threads=1, progress=false, render=false]
evaluation: null
# budget=smoke gives the generic episodic algorithms 4,096 env steps, while a plugin's own algorithm may
# count its own smoke budget (the soft crawler's soft_coopt: 24 env steps; the beacons: iterations):
# the leaderboard flags a space whose methods differ, and the suite does not fail on it.
equal_budget: false
methods: applicable
spaces:
  all: null
  # An env step of the FEM crawler is a second of simulated time: the generic algorithms get
  # soft_coopt's smoke budget (24 env steps) instead of the rigid bodies' 4,096.
  soft_crawler:
    methods:
      coopt: [algorithm.total_steps=24, algorithm.steps_per_iter=12, algorithm.designs_per_iter=4,
              algorithm.eval_episodes=1]
      fixed_design: [algorithm.total_steps=24, algorithm.steps_per_iter=12, algorithm.envs=4,
                     algorithm.eval_episodes=1]
      random_search: [algorithm.total_steps=24, algorithm.steps_per_iter=12, algorithm.envs=4,
                      algorithm.eval_episodes=1]
