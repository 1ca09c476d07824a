"""Frames and MP4 videos of a design and its controller (any env with ``render_mode="rgb_array"``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

from coopt_core.video import write_mp4

__all__ = ["record", "rollout_frames", "write_mp4"]

Policy = Callable[[np.ndarray], np.ndarray]


def rollout_frames(env: gym.Env, policy: Policy | None = None, steps: int = 200, every: int = 1,
                   seed: int | None = 0) -> list[np.ndarray]:
    """Run one episode (at most ``steps`` steps) and return every ``every``-th rendered frame.

    Args:
        env: An environment rendering RGB arrays.
        policy: Maps an observation to an action; zero actions when None.
        steps: Step limit.
        every: Keep one frame in this many steps.
        seed: Reset seed.
    """
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    for t in range(steps):
        action = np.zeros(env.action_space.shape, dtype=np.float32) if policy is None else policy(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        if (t + 1) % every == 0:
            frames.append(env.render())
        if terminated or truncated:
            break
    return [np.asarray(f) for f in frames if f is not None]


def record(env: gym.Env, path: str | Path, policy: Policy | None = None, steps: int = 200, every: int = 1,
           seed: int | None = 0) -> Path:
    """Roll out ``policy`` on ``env`` and write the MP4 to ``path`` (played at real time / ``every``)."""
    frames = rollout_frames(env, policy, steps=steps, every=every, seed=seed)
    fps = int(env.metadata.get("render_fps", 60)) // max(every, 1)
    return write_mp4(frames, path, fps=max(fps, 1))
