# Bayesian optimization over designs (Optuna GPSampler); the thesis fits ~10 designs in the budget of
# one co-optimization run. One fresh controller per design, as in the thesis.
name: bayesopt
total_steps: "${by_budget:{smoke: 4096, default: 200000, paper: 1000000000}}"
num_designs: "${by_budget:{smoke: 2, default: 10, paper: 10}}"
steps_per_iter: "${by_budget:{smoke: 1024, default: 8192, paper: 65536}}"
envs: 8
eval_episodes: 5
top_k: ${top_k}
startup_trials: "${by_budget:{smoke: 1, default: 3, paper: 3}}"
