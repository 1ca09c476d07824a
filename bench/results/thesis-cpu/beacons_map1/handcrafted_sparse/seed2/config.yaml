budget:
  name: default
seed: 2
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
space:
  name: beacon_grid
  map: ../shared/maps/map1.txt
  channels: 8
  grid: null
algorithm:
  name: fixed_allocation
  allocation: sparse
  iterations: 4000
  batch_size: 500
  chunk: 100
  optimizer: adam
  lr: 0.001
  momentum: 0.9
  lr_final: 0.0001
  lr_drop_at: 1000000
  schedule_length: 1100000
  knn: true
  knn_database: 20000
  knn_ks:
  - 1
  - 5
  - 10
  - 20
  knn_features: log
  device: null
sim:
  name: rf_propagation
  p0: 0.000625
  zeta: 2.0
  wall_attenuation: 1.0
  beta: null
  noise_var: 0.0001
  tau: 1.0
  min_distance: 0.001
  prune_below: 1.0e-07
task:
  name: localization
  test_spacing: 20.0
  samples_per_location: 100
  worst_case_block: 20
  failure_thresholds:
  - 0.1
  - 0.2
distribution:
  name: softmax_relaxation
  alpha0: 1.0
  gamma: 1.25e-09
  hard_after: 900000
  lam: 0.2
  lam_schedule: annealed
  lam_decay: 0.25
  lam_every: 100000
  init_std: 0.01
  lr: 0.01
  device: null
controller:
  name: inference_net
  blocks: 3
  layers_per_block: 2
  width: 256
  pool: 4
  batchnorm: true
  input_transform: none
