name: coopt
total_steps: "${by_budget:{smoke: 4096, default: 200000, paper: 1000000000}}"
steps_per_iter: "${by_budget:{smoke: 2048, default: 8192, paper: 65536}}"
designs_per_iter: 8
warmup_steps: "${by_budget:{smoke: 0, default: 20000, paper: 100000000}}"
mode_steps: "${by_budget:{smoke: 0, default: 20000, paper: 100000000}}"
fresh_mode_controller: false
eval_episodes: 5
top_k: ${top_k}
