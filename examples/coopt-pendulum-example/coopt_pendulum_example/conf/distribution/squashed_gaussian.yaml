name: squashed_gaussian
lr: 0.05
init_std: 1.0
