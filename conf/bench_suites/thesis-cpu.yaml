# The thesis's experiments at CPU scale, each run within about 1.5 h of one core (measured: 1-6 CPU-min
# per beacon run, 9-13 per Walker or Ant run, 48-57 per crawler run, 76-90 per N-LIMB run or its baseline;
# docs/rl_results.md, docs/grammar_results.md, docs/beacons_results.md, docs/soft_fem_results.md; the
# thesis itself ran 1-1.5B env steps per run):
#   chapter 2: beacon placement on Map 1 (../shared/maps/map1.txt, relative to the repository root):
#              the learned allocation against the handcrafted dense and sparse ones, network and kNN;
#   chapter 3: Walker and Ant on level ground, co-optimization against the default design (3 seeds),
#              random designs, Bayesian optimization and CMA-ES (seed 0); Walker on the incline;
#   chapter 4: N-LIMB against random designs on Gaps and Walls (2 seeds);
#   chapter 5: the soft crawler's co-optimization (3 seeds) against the tuned expert gait.
description: The thesis's chapters 2-5 at CPU scale (up to about 1.5 h of one core per run).
budget: default
seeds: [0, 1, 2]
overrides: [threads=1, progress=false]
evaluation: {seed: 1000, episodes: 10}
methods:
  # chapter 3: the Hopper's 6M schedule (docs/benchmarks.md) scaled to 3M env steps
  coopt:
    algorithm: coopt
    overrides: [algorithm.warmup_steps=600000, algorithm.mode_steps=1500000, distribution.prune_every=120000,
                distribution.lr=0.3]
  fixed_design: {algorithm: fixed_design}
  random_search: {algorithm: random_search, seeds: [0], overrides: [algorithm.num_designs=10]}
  bayesopt: {algorithm: bayesopt, seeds: [0], overrides: [algorithm.num_designs=10]}
  cmaes: {algorithm: cmaes, seeds: [0], overrides: [algorithm.num_designs=10]}
  # chapter 4: warm-up 10%, final phase on the mode 30% (the Flat result's schedule); the checkpoints
  # kept over training give figure 4.6 (bench/grammar/generalization.py NLIMB_RUN RANDOM_DESIGNS_RUN)
  nlimb:
    algorithm: coopt
    seeds: [0, 1]
    overrides: [algorithm.warmup_steps=300000, algorithm.mode_steps=900000,
                "keep_checkpoints=[0.05,0.1,0.3,0.6,0.9]"]
  random_designs: {algorithm: random_search, seeds: [0, 1], overrides: [algorithm.num_designs=20]}
  # chapter 2: the default budget (4000 iterations, batch 500; at 2000 x 256 the network is too weak
  # to rank the allocations: docs/beacons_results.md), annealed lambda, kNN on every allocation too
  learned_allocation:
    algorithm: end_to_end
    overrides: [distribution.lam_schedule=annealed, algorithm.knn=true]
  handcrafted_dense:
    algorithm: fixed_allocation
    overrides: [algorithm.allocation=dense, algorithm.knn=true]
  handcrafted_sparse:
    algorithm: fixed_allocation
    overrides: [algorithm.allocation=sparse, algorithm.knn=true]
  # A database, not a training budget.
  knn: {algorithm: knn, equal_budget: false, overrides: [algorithm.allocation=dense]}
  # chapter 5: coopt_cpu's schedule at 12,000 env steps
  soft_coopt:
    algorithm: soft_coopt
    overrides: [algorithm.total_steps=12000, algorithm.designs_per_iter=16, algorithm.steps_per_iter=320,
                distribution.decay_start=2400, distribution.decay_end=11400, trainer.learning_starts=1200,
                trainer.batch_size=512]
  expert_gait: {algorithm: expert_gait, seeds: [0], equal_budget: false}
spaces:
  walker:
    overrides: [algorithm.total_steps=3000000]
    methods: [coopt, fixed_design, random_search, bayesopt, cmaes]
  ant:
    overrides: [algorithm.total_steps=3000000]
    methods: [coopt, fixed_design, random_search, bayesopt, cmaes]
  walker_incline:
    space: walker
    overrides: [algorithm.total_steps=3000000, task.terrain=incline]
    methods: [coopt, fixed_design]
  hexapod_gaps:
    space: hexapod_grammar
    sim: mujoco
    overrides: [algorithm.total_steps=3000000, task.terrain=gaps]
    methods: [nlimb, random_designs]
    columns: [distribution_entropy]
  hexapod_walls:
    space: hexapod_grammar
    sim: mujoco
    overrides: [algorithm.total_steps=3000000, task.terrain=walls]
    methods: [nlimb, random_designs]
    columns: [distribution_entropy]
  beacons_map1:
    space: beacon_grid
    overrides: [space.map=../shared/maps/map1.txt]
    methods: [learned_allocation, handcrafted_dense, handcrafted_sparse, knn]
    evaluation: null
    # table 2.1's columns: kNN inference on the same allocation, the beacons, the worst case, failures
    columns: [knn.rmse, beacons, network.worst_rmse, network.fail_0.1]
  crawler:
    space: soft_crawler
    overrides: []
    methods: [soft_coopt, expert_gait]
    evaluation: null
