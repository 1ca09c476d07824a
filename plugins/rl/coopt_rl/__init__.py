"""Learning components of chapter 3: design-conditioned PPO, a Gaussian-mixture design distribution,
and CMA-ES / Bayesian-optimization baselines over designs."""

from coopt_rl.gmm import GMMDistribution
from coopt_rl.gym_env import GymBatchEnv, evaluate_gym, train_gym
from coopt_rl.policy import GaussianMLPPolicy
from coopt_rl.ppo import PPO, PPOConfig

__all__ = ["GMMDistribution", "GaussianMLPPolicy", "GymBatchEnv", "PPO", "PPOConfig", "evaluate_gym", "train_gym"]
