# A suite this plugin ships: `coopt bench pendulum` finds it in the bench_suites/ folder of the config
# directory the plugin registers (register_config_dirs), as it finds the plugin's component configs.
description: The pendulum arm, co-optimization against its default design and random designs.
budget: smoke
seeds: [0, 1, 2]
overrides: [threads=1, progress=false]
evaluation: {seed: 1000, episodes: 4}
methods:
  coopt: {algorithm: coopt}
  default_design: {algorithm: fixed_design}
  random_designs: {algorithm: random_search, overrides: [algorithm.num_designs=4]}
spaces:
  pendulum_arm:
    overrides: [algorithm.total_steps=21600]  # four CEM generations of 5,400 env steps
