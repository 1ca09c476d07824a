# Design-conditioned PPO. Every parameter and its default is a field of
# coopt_rl.trainer.PPOTrainerConfig (the node schema/trainer/ppo); this file sets the budget-dependent ones.
# Large minibatches: on CPU a PPO update costs ~1.5 us/sample at 4096 vs 23 us at SB3's 64, so a
# rollout of 8 designs x 512 steps is cut in 4 minibatches of 1024.
defaults:
  - /schema/trainer/ppo@_here_
  - _self_
name: ppo
n_steps: "${by_budget:{smoke: 64, default: 512, paper: 512}}"
epochs: "${by_budget:{smoke: 2, default: 10, paper: 10}}"
