name: fixed_design
total_steps: "${by_budget:{smoke: 4096, default: 200000, paper: 1000000000}}"
steps_per_iter: "${by_budget:{smoke: 1024, default: 8192, paper: 65536}}"
envs: 8
design: null
eval_episodes: 5
