# The core coopt loop, chapter 5 settings: one episode (20 actions) per sampled design per iteration.
# paper: 96 designs x 20 steps per iteration, 1M steps (8 days on 32 cores in the thesis).
name: soft_coopt
total_steps: "${by_budget:{smoke: 24, default: 20000, paper: 1000000}}"
steps_per_iter: "${by_budget:{smoke: 12, default: 160, paper: 1920}}"
designs_per_iter: "${by_budget:{smoke: 4, default: 8, paper: 96}}"
warmup_steps: 0
mode_steps: 0
eval_episodes: 1
top_k: ${top_k}
