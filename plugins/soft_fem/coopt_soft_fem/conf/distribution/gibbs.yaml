# Uniform until decay_start env steps, then the entropy target falls linearly to final_entropy.
name: gibbs
decay_start: "${by_budget:{smoke: 8, default: 4000, paper: 200000}}"
decay_end: "${by_budget:{smoke: 24, default: 19000, paper: 950000}}"
final_entropy: 0.0
initial_return: 0.0
# null = the run's device (the top-level `device`); or auto, cpu, cuda, cuda:N for this component alone
device: null
