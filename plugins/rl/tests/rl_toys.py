"""Toy problems with known solutions for the rl plugin's tests."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from omegaconf import OmegaConf

from coopt_core.design_space import BoxDesignSpace
from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.simulator import EpisodicSimulator
from coopt_core.task import Task

OPTIMUM = np.array([0.7, 0.25])


class PointMass(gym.Env):
    """1-D point mass between walls at +-2, pushed by a bounded force; reward -x^2 - 0.01 a^2 per step.

    Doing nothing scores about -16.7 on average (x stays at its start in [-1, 1]); a good controller
    brakes into the origin and scores above -3.
    """

    def __init__(self, horizon: int = 50, design_cost: float = 0.0, design: np.ndarray | None = None):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.horizon, self.design_cost = horizon, design_cost
        self.design = np.zeros(2) if design is None else np.asarray(design)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.v, self.t = float(self.np_random.uniform(-1, 1)), 0.0, 0
        return np.array([self.x, self.v], np.float32), {}

    def step(self, action):
        a = float(np.clip(action[0], -1, 1))
        self.v += 0.1 * a
        self.x += 0.1 * self.v
        if abs(self.x) > 2.0:  # walls keep the reward bounded
            self.x, self.v = float(np.clip(self.x, -2.0, 2.0)), 0.0
        self.t += 1
        r = -(self.x**2) - 0.01 * a * a - self.design_cost * float(np.sum((self.design - OPTIMUM) ** 2))
        return np.array([self.x, self.v], np.float32), r, False, self.t >= self.horizon, {}


class ToySim(EpisodicSimulator):
    """Point mass whose per-step reward loses ||design - OPTIMUM||^2: the best design is OPTIMUM."""

    accepts = ("continuous",)
    name = "toy"

    def _make_env(self, space, design, task, seed):
        return PointMass(horizon=20, design_cost=1.0, design=design)


def toy_space() -> BoxDesignSpace:
    space = BoxDesignSpace(["a", "b"], [0.0, 0.0], [1.0, 1.0], default=[0.2, 0.8])
    space.name = "toy_box"
    return space


def make_ctx(tmp_path: Path, cfg: dict, seed: int = 0) -> RunContext:
    import coopt_rl.plugin

    task = Task()
    task.name = "reach"
    cfg = {"controller": SMALL_MLP, **cfg}
    return RunContext(
        cfg=OmegaConf.create(cfg), space=toy_space(), simulator=ToySim(), task=task, seed=seed,
        np_rng=np.random.default_rng(seed), torch_gen=torch.Generator().manual_seed(seed), run_dir=tmp_path,
        registry=Registry(plugins=[coopt_rl.plugin], load_entry_points=False),
    )


# small and quiet (action std 0.6): on the toys the design signal should dominate the returns
SMALL_PPO = {"name": "ppo", "n_steps": 20, "epochs": 4, "minibatches": 2, "lr": 0.001}
SMALL_MLP = {"name": "mlp", "hidden": [32, 32], "log_std_init": -0.5}
