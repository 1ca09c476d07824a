"""The simulator: swing-up of a torque-limited pendulum, as a gymnasium environment."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from coopt_core import DesignSpace, EpisodicSimulator, Task


class PendulumEnv(gym.Env):
    """Point-mass pendulum ``m l^2 θ'' = u - m g l sin θ - b θ'``, starting hanging down.

    Reward per step: ``-(angle_error² + 0.1 θ'² + 0.001 u²)``; episodes last ``horizon`` steps.
    """

    metadata = {"render_modes": []}

    def __init__(self, length: float, mass: float, max_torque: float = 2.0, horizon: int = 100,
                 dt: float = 0.05) -> None:
        self.length, self.mass, self.max_torque = float(length), float(mass), float(max_torque)
        self.horizon, self.dt = int(horizon), float(dt)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-max_torque, max_torque, shape=(1,), dtype=np.float32)

    def _obs(self) -> np.ndarray:
        return np.array([np.cos(self.theta), np.sin(self.theta), self.omega], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.theta = np.pi + self.np_random.uniform(-0.1, 0.1)
        self.omega = 0.0
        self.t = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        u = float(np.clip(np.asarray(action).reshape(-1)[0], -self.max_torque, self.max_torque))
        inertia = self.mass * self.length**2
        alpha = (u - self.mass * 9.81 * self.length * np.sin(self.theta) - 0.05 * self.omega) / inertia
        self.omega = float(np.clip(self.omega + alpha * self.dt, -20.0, 20.0))
        self.theta += self.omega * self.dt
        error = (self.theta + np.pi) % (2 * np.pi) - np.pi
        reward = -(error**2 + 0.1 * self.omega**2 + 0.001 * u**2)
        self.t += 1
        return self._obs(), float(reward), False, self.t >= self.horizon, {}


class PendulumSimulator(EpisodicSimulator):
    """Simulates ``pendulum`` designs on the ``swing_up`` task.

    Args:
        max_torque: Torque limit (N m).
        dt: Time step (s).
        executor: Where a batch's shards run (``"inline"`` or ``"process"``).
        workers: Shards of a batch (None: the free cores).
    """

    accepts = ("pendulum",)
    tasks = ("swing_up",)

    def __init__(self, max_torque: float = 2.0, dt: float = 0.05, executor: str = "inline",
                 workers: int | None = 1) -> None:
        super().__init__(executor=executor, workers=workers)
        self.max_torque, self.dt = max_torque, dt

    def _make_env(self, space: DesignSpace, design: np.ndarray, task: Task, seed: int | None) -> gym.Env:
        env = PendulumEnv(design[0], design[1], self.max_torque, int(task.params.get("horizon", 100)), self.dt)
        env.reset(seed=seed)
        return env
