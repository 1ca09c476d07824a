# The default sweep launcher: Hydra's joblib launcher with COOPT_SWEEP_JOBS parallel runs (default 2).
# Any other Hydra launcher works too: hydra/launcher=basic, submitit_local, submitit_slurm, ray.
defaults:
  - joblib
  - _self_
n_jobs: ${oc.env:COOPT_SWEEP_JOBS,2}
