"""Toy environments for the soft-crawler plugin's tests (the crawler's design space, no FEM)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from coopt_core.simulator import EpisodicSimulator


class Bandit(gym.Env):
    """5 steps; reward -(a - target)^2 / 2025 summed, the target depends on the design's slot 0."""

    def __init__(self, design):
        self.target = np.array([80.0, 10.0, 45.0]) if design[0] else np.array([10.0, 80.0, 45.0])
        self.observation_space = gym.spaces.Box(-1, 1, (12,), np.float32)
        self.action_space = gym.spaces.Box(0.0, 90.0, (3,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(12, np.float32), {}

    def step(self, a):
        self.t += 1
        r = -float(np.sum((np.asarray(a) - self.target) ** 2)) / 2025.0
        return np.zeros(12, np.float32), r, False, self.t >= 5, {}


class BanditSim(EpisodicSimulator):
    accepts = ("soft_crawler",)
    name = "bandit"

    def _make_env(self, space, design, task, seed):
        return Bandit(design)
