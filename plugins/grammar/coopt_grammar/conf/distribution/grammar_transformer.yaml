# Autoregressive transformer over expansion rules (thesis section 4.4, table 4.1). The thesis uses
# d_model 256; on 2 CPU cores the default budget uses 64.
name: grammar_transformer
d_model: "${by_budget:{smoke: 32, default: 64, paper: 256}}"
heads: 4
layers: 1
lr: 0.001
weight_decay: 0.018
epochs: 2
clip: 0.2
ent_coef: 0.02
max_grad_norm: 0.1
seed: ${seed}
baseline_decay: 0.0
# null = the run's device (the top-level `device`); or auto, cpu, cuda, cuda:N for this component alone
device: null
