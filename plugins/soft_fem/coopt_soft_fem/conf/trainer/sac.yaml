# Chapter 5's SAC: hidden [400, 200, 100], replay 100k, batch 512, gamma 0.95, lr 6e-4 / 2e-3, tau 0.01.
name: sac
hidden: [400, 200, 100]
buffer_size: 100000
batch_size: "${by_budget:{smoke: 32, default: 256, paper: 512}}"
gamma: 0.95
policy_lr: 0.0006
q_lr: 0.002
tau: 0.01
learning_starts: "${by_budget:{smoke: 8, default: 2000, paper: 10000}}"
updates_per_step: 1.0
init_alpha: 0.1
threads: 1
# null = the run's device (the top-level `device`); or auto, cpu, cuda, cuda:N for this component alone
device: null
