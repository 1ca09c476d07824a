"""A ``gymnasium.Env`` for one robot design on a locomotion task, over any rigid engine."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import REWARD_TERMS, LocomotionRunner, LocomotionTask, RigidShard


class RigidLocomotionEnv(gym.Env):
    """One design walking on a terrain; identical semantics on every engine.

    Actions are controls in ``[-1, 1]`` per actuator (torque = gear * control). ``info`` has
    ``unstable`` (the simulation diverged; the episode ended) and ``reward_terms``.

    Args:
        shard_factory: Builds the engine shard (called once; the engine is never reconnected).
        robot: The robot.
        task: The locomotion task.
        features: Design features (appended to observations when ``task.append_design``).
        seed: Seed of the reset noise.
        render_mode: ``"rgb_array"`` or None.
        width: Frame width.
        height: Frame height.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 60}

    def __init__(self, shard_factory: Callable[[], RigidShard], robot: RobotDescription, task: LocomotionTask,
                 features: np.ndarray | None = None, seed: int | None = None, render_mode: str | None = None,
                 width: int = 320, height: int = 240) -> None:
        self.task = task
        self.render_mode = render_mode
        self.width, self.height = width, height
        feats = None if features is None else np.asarray(features, dtype=np.float32)[None, :]
        self.runner = LocomotionRunner(shard_factory(), [robot], task, features=feats, seed=seed)
        self._spaces()
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / task.dt))}

    def _spaces(self) -> None:
        n_obs = int(self.runner.obs_sizes[0])
        self.observation_space = gym.spaces.Box(-5.0, 5.0, shape=(n_obs,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(int(self.runner.n_act[0]),), dtype=np.float32)

    @property
    def robot(self) -> RobotDescription:
        """The current robot."""
        return self.runner.robots[0]

    def set_robot(self, robot: RobotDescription, features: np.ndarray | None = None) -> None:
        """Switch to another design (rebuilds the model; takes effect at the next reset)."""
        feats = None if features is None else np.asarray(features, dtype=np.float32)[None, :]
        self.runner.set_robots([robot], feats)
        self._spaces()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.runner.seed_robots([seed])
        if self.task.resamples_terrain:  # a new obstacle layout every episode
            self.runner.set_terrain(self.task.terrain_for(int(self.np_random.integers(2**31 - 1))))
        obs = self.runner.reset()
        return obs[0, : self.observation_space.shape[0]].copy(), {}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(1, -1)
        obs, reward, term, trunc, unstable = self.runner.step(a)
        info = {"unstable": bool(unstable[0]),
                "reward_terms": dict(zip(REWARD_TERMS, map(float, self.runner.last_terms[0])))}
        return (obs[0, : self.observation_space.shape[0]].copy(), float(reward[0]), bool(term[0]), bool(trunc[0]),
                info)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.runner.shard.render(0, self.width, self.height)

    def close(self) -> None:
        self.runner.shard.close()
