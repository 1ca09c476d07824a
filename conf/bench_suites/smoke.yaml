# Every installed design space with every algorithm whose components accept it (the checks a run
# makes before its first iteration), one seed each at budget=smoke. `coopt bench smoke --dry-run`
# lists the runs; docs/bench.md gives its runtime and the part the tests run.
description: Every installed design space with every applicable algorithm, one seed, budget=smoke.
budget: smoke
seeds: [0]
overrides: [threads=1, progress=false]
evaluation: null
# budget=smoke does not give every algorithm the same budget (fixed_design 2,048 env steps, the other
# episodic ones 4,096): the leaderboard flags it, and the suite does not fail on it.
equal_budget: false
methods: applicable
spaces: all
