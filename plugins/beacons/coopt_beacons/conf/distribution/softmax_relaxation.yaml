name: softmax_relaxation
# Schedules are in the paper's iterations; end_to_end compresses them to its own iteration budget.
alpha0: 1.0
gamma: 1.25e-9
hard_after: 900000
lam: 0.2
# fixed | annealed (0.2 decayed by 0.25 every 100k iterations)
lam_schedule: annealed
lam_decay: 0.25
lam_every: 100000
init_std: 0.01
lr: 0.01
# null = the run's device (the top-level `device`); or auto, cpu, cuda, cuda:N for this component alone
device: null
