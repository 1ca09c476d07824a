# Primary config of `coopt run`. Component groups (space, sim, task, algorithm, trainer,
# distribution, controller) are added with `+group=name`; plugins contribute their options.
defaults:
  - budget: default
  - override hydra/launcher: joblib
  - _self_

seed: 0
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
  launcher:
    n_jobs: ${oc.env:COOPT_SWEEP_JOBS,2}
  job_logging:
    root:
      level: WARNING
