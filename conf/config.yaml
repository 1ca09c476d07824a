# Primary config of `coopt run`. Component groups (space, sim, task, algorithm, trainer,
# distribution, controller) are added with `+group=name`; plugins contribute their options.
defaults:
  - budget: default
  - override hydra/launcher: coopt_joblib
  - _self_

seed: 0
# Where tensors live: auto (CUDA where torch sees a CUDA device, else the CPU), cpu, cuda or cuda:N.
# Components that own tensors follow it unless their own `device` says otherwise (trainer.device=cpu).
device: auto
# torch/BLAS threads; null = the cores that are free when the run starts.
threads: null
# Write a checkpoint every this many iterations (and always at the end).
checkpoint_every: 1
# Also keep a copy of the checkpoint when progress first reaches each of these fractions of the
# budget (checkpoints/at_<fraction>.pt), e.g. [0.25, 0.5, 0.75, 1.0] to evaluate over training.
keep_checkpoints: []
# Number of best designs kept in designs/.
top_k: 5
# Show a progress bar on the terminal.
progress: true
# Render the best design at the end of a run (designs/best.mp4 or best.png, as the simulator renders);
# false skips these rollouts (benchmark suites, CI). Plots of the metrics are drawn either way.
render: true
# Experiment trackers that receive every record of metrics.jsonl, the config and the summary
# (docs/tracking.md): tensorboard (event files in <run>/tb/), mlflow, or a plugin's; [] for none.
# A logger with settings: loggers=[tensorboard,{name:mlflow,tracking_uri:'file:///abs/mlruns'}].
loggers: [tensorboard]
# A run directory that already holds a run (a summary.json, metrics.jsonl or checkpoint) is refused:
# continue it with `coopt resume DIR` or choose another directory. true = delete that run's files and
# start over there (in a sweep: each job's directory).
overwrite: false
# Where sim.executor=ray runs: address null = a local Ray started for the run and stopped after it;
# 'auto' or 'ray://host:port' = an existing cluster. Each shard's actor reserves num_cpus; a lost
# worker's shard is rebuilt and replayed (up to replay_limit steps since its batch's last reset).
# channel: how steps reach the actors: direct (a connection to each actor), actor (Ray actor calls),
# auto (direct, except for a ray:// client driver).
ray:
  address: null
  num_cpus: 1.0
  replay_limit: 100000
  rebuild_timeout_s: 60.0
  channel: auto

hydra:
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${space.name}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}_${space.name}
    subdir: ${hydra.job.num}
  job:
    name: coopt
    chdir: false
  help:
    app_name: coopt run
  job_logging:
    root:
      level: WARNING
