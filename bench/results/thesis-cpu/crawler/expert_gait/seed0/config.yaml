budget:
  name: default
seed: 0
device: auto
threads: 1
checkpoint_every: 1
keep_checkpoints: []
top_k: 5
progress: false
render: true
loggers:
- tensorboard
overwrite: false
ray:
  address: null
  num_cpus: 1.0
  replay_limit: 100000
  rebuild_timeout_s: 60.0
  channel: auto
space:
  name: soft_crawler
  min_legs: 3
  max_legs: 6
  symmetry: true
algorithm:
  name: expert_gait
  phase_start: 0.0
  phase_stop: 180.0
  phase_step: 10.0
  amplitude: 45.0
  mean: 45.0
  period: 4.0
  design: null
sim:
  name: soft_fem
  mode: reduced
  mode_tol: 0.0032
  hyper_tol: 0.001
  preset: null
  dt: 0.01
  rayleigh_mass: 0.1
  rayleigh_stiffness: 0.1
  friction: 1.2
  friction_solver: newton
  p_max: 90.0
  rate: 150.0
  control_period: 1.0
  pressure_map:
    real:
    - 10.0
    - 90.0
    sim:
    - 29.5
    - 343.5
  tangent_every: 1
  row_precision: auto
  leg: {}
  executor: process
  workers: null
task:
  name: crawl
  episode_seconds: 20.0
  forward_angle: 22.5
trainer:
  name: sac
  hidden:
  - 400
  - 200
  - 100
  buffer_size: 100000
  batch_size: 256
  gamma: 0.95
  policy_lr: 0.0006
  q_lr: 0.002
  tau: 0.01
  learning_starts: 2000
  updates_per_step: 1.0
  init_alpha: 0.1
  threads: 1
  device: null
distribution:
  name: gibbs
  decay_start: 4000
  decay_end: 19000
  final_entropy: 0.0
  initial_return: 0.0
  device: null
