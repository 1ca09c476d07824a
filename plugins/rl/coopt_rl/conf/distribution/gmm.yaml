# Gaussian mixture over the design box (thesis ch. 3): 8 components, random means, std = half of each
# parameter's range; the worst component is pruned every prune_every env steps after the warm-up.
name: gmm
components: 8
init_std: 1.0
min_std: 0.02
lr: "${by_budget:{smoke: 0.2, default: 0.1, paper: 0.02}}"
baseline_decay: 0.9
prune_every: "${by_budget:{smoke: 1024, default: 40000, paper: 100000000}}"
prune_count: 1
min_components: 1
seed: ${seed}
# null = the run's device (the top-level `device`); or auto, cpu, cuda, cuda:N for this component alone
device: null
