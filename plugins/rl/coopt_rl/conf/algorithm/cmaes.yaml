# CMA-ES over designs (unit-box coordinates, started at the default design); one fresh controller per
# proposed design, trained for total_steps / num_designs steps on `envs` copies, then evaluated.
name: cmaes
total_steps: "${by_budget:{smoke: 4096, default: 200000, paper: 1000000000}}"
num_designs: "${by_budget:{smoke: 2, default: 12, paper: 100}}"
steps_per_iter: "${by_budget:{smoke: 1024, default: 8192, paper: 65536}}"
envs: 8
eval_episodes: 5
top_k: ${top_k}
sigma0: 0.3
popsize: null
