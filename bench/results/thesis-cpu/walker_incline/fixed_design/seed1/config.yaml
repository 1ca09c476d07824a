budget:
  name: default
seed: 1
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
  name: walker
  low_scale: 0.5
  high_scale: 1.5
algorithm:
  name: fixed_design
  total_steps: 3000000
  steps_per_iter: 8192
  envs: 8
  design: null
  eval_episodes: 5
sim:
  name: mujoco
  workers: null
  executor: rollout
  width: 320
  height: 240
task:
  name: locomotion
  terrain: incline
  terrain_params: {}
  max_steps: 1000
  timestep: 0.004125
  frame_skip: 4
  alive_bonus: 1.0
  dead_cost: 1.0
  progress_weight: 1.0
  electricity_cost: 2.0
  stall_torque_cost: 0.1
  joints_at_limit_cost: 0.1
  target_distance: 1000.0
  min_height: null
  max_abs_pitch: null
  reset_noise: 0.1
  append_design: false
  instability_speed: 1000.0
  height_scan: false
  scan_x: null
  scan_y: null
  resample_terrain: false
trainer:
  name: ppo
  n_steps: 512
  epochs: 10
  minibatches: 4
  lr: 0.0003
  lr_min: 1.0e-05
  lr_max: 0.003
  target_kl: 0.02
  adaptive_lr: true
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  vf_coef: 0.5
  ent_coef: 0.0
  max_grad_norm: 1.0
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
  threads: null
  keep_episodes: true
  device: null
distribution:
  name: gmm
  components: 8
  init_std: 1.0
  min_std: 0.02
  lr: 0.1
  baseline_decay: 0.9
  prune_every: 40000
  prune_count: 1
  min_components: 1
  seed: 1
  device: null
controller:
  name: mlp
  hidden:
  - 128
  - 128
  - 128
  log_std_init: 0.0
