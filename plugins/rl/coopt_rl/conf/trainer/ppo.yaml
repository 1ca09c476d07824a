# Design-conditioned PPO. Large minibatches: on CPU a PPO update costs ~1.5 us/sample at 4096 vs
# 23 us at SB3's 64, so a rollout of 8 designs x 512 steps is cut in 4 minibatches of 1024.
name: ppo
n_steps: "${by_budget:{smoke: 64, default: 512, paper: 512}}"
epochs: "${by_budget:{smoke: 2, default: 10, paper: 10}}"
minibatches: 4
lr: 0.0003
lr_min: 0.00001
lr_max: 0.003
target_kl: 0.02
adaptive_lr: true
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
vf_coef: 0.5
ent_coef: 0.0
max_grad_norm: 1.0
norm_obs: true
norm_reward: true
hidden: [128, 128, 128]
log_std_init: 0.0
threads: null
keep_episodes: true
