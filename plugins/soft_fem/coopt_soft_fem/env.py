"""The crawler as a gymnasium environment: open-loop pressure commands, one per second."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from coopt_core.batch import SnapshotEnv, restore_array, snapshot_part
from coopt_soft_fem.fem.model import ModelBase

N_HISTORY = 4


class PressureMap:
    """Affine real -> simulated pressure map (the thesis's calibration), clamped at 0.

    Args:
        real: Two real pressures (kPa).
        sim: The simulated pressures giving the same bending.
    """

    def __init__(self, real: tuple[float, float] = (10.0, 90.0), sim: tuple[float, float] = (29.5, 343.5)) -> None:
        (r0, r1), (s0, s1) = real, sim
        self.slope = (s1 - s0) / (r1 - r0)
        self.offset = s0 - self.slope * r0

    def __call__(self, real: np.ndarray) -> np.ndarray:
        return np.maximum(0.0, self.offset + self.slope * np.asarray(real, dtype=float))


class CrawlerEnv(SnapshotEnv, gym.Env):
    """One crawler design on the floor.

    Action: target pressures of the 3 regulators in kPa (0 to ``p_max``), held for one control
    period (1 s = 100 steps); regulators slew toward the target at ``rate`` kPa/s and the regulator
    pressure is mapped to the simulator by :class:`PressureMap`. Observation: the last 4 actions,
    scaled to [-1, 1] (the policy adds the design encoding: 32 + 12 = 44 inputs). Reward: forward
    distance of the disk centre during the period, in cm. An unstable step ends the episode with
    ``info["unstable"] = True`` and reward 0. Its batches snapshot (a
    :class:`~coopt_core.batch.SnapshotEnv`: regulator pressures, action history and the model's
    :meth:`~coopt_soft_fem.fem.model.ModelBase.get_state`), so a restored batch steps on bit for bit.

    Args:
        model: A full or reduced model of the design.
        forward: Unit forward direction in the floor plane.
        episode_seconds: Episode length.
        control_period: Seconds per action.
        p_max: Largest regulator pressure (kPa).
        rate: Regulator slew rate (kPa/s).
        pressure_map: Real -> simulated pressure.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, model: ModelBase, forward: np.ndarray, episode_seconds: float = 20.0,
                 control_period: float = 1.0, p_max: float = 90.0, rate: float = 150.0,
                 pressure_map: PressureMap | None = None) -> None:
        self.model = model
        self.forward = np.asarray(forward, dtype=float)[:2]
        self.dt = model.scene.params.dt
        self.sub_steps = max(1, int(round(control_period / self.dt)))
        self.max_actions = max(1, int(round(episode_seconds / control_period)))
        self.p_max, self.rate = float(p_max), float(rate)
        self.pressure_map = pressure_map or PressureMap()
        self.n_reg = model.scene.n_regulators
        self.action_space = gym.spaces.Box(0.0, self.p_max, (self.n_reg,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (N_HISTORY * self.n_reg,), dtype=np.float32)
        self._reset_state()

    def _reset_state(self) -> None:
        self.model.reset()
        self.pressure = np.zeros(self.n_reg)
        self.history = np.zeros((N_HISTORY, self.n_reg))
        self.t = 0
        self.trace: list[np.ndarray] = []

    def snapshot_state(self) -> dict[str, Any]:
        return {"pressure": self.pressure.copy(), "history": self.history.copy(), "t": self.t,
                "trace": [p.copy() for p in self.trace], "model": self.model.get_state()}

    def restore_state(self, state: dict[str, Any]) -> None:
        what = f"a {type(self).__name__} ({type(self.model).__name__})"
        pressure, history = np.empty_like(self.pressure), np.empty_like(self.history)
        restore_array(pressure, snapshot_part(state, "pressure", np.ndarray, what), what)
        restore_array(history, snapshot_part(state, "history", np.ndarray, what), what)
        trace = [np.empty(self.n_reg) for _ in snapshot_part(state, "trace", list, what)]
        for out, p in zip(trace, state["trace"]):
            restore_array(out, p, what)
        t = int(snapshot_part(state, "t", int, what))
        self.model.set_state(snapshot_part(state, "model", dict, what))
        self.pressure, self.history, self.t, self.trace = pressure, history, t, trace

    def _obs(self) -> np.ndarray:
        return (self.history / self.p_max * 2.0 - 1.0).astype(np.float32).ravel()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._reset_state()
        return self._obs(), {}

    def step(self, action):
        target = np.clip(np.asarray(action, dtype=float).reshape(-1), 0.0, self.p_max)
        x0 = self.model.centre(0)[:2] @ self.forward
        ok = True
        dp = self.rate * self.dt
        for _ in range(self.sub_steps):
            self.pressure = self.pressure + np.clip(target - self.pressure, -dp, dp)
            if not self.model.step(self.pressure_map(self.pressure)):
                ok = False
                break
        self.t += 1
        self.history = np.vstack([self.history[1:], target[None]])
        self.trace.append(self.pressure.copy())
        info: dict[str, Any] = {"pressure": self.pressure.copy()}
        if not ok:
            info.update(unstable=True, reason=self.model.reason)
            return self._obs(), 0.0, True, False, info
        reward = float((self.model.centre(0)[:2] @ self.forward - x0) / 10.0)
        return self._obs(), reward, False, self.t >= self.max_actions, info
