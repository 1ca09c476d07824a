"""Frames and MP4 videos of a design and its controller (any env with ``render_mode="rgb_array"``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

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


def write_mp4(frames: list[np.ndarray], path: str | Path, fps: int = 30) -> Path:
    """Encode RGB frames as an H.264 MP4 with imageio-ffmpeg's bundled ffmpeg."""
    import imageio_ffmpeg

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = frames[0].shape[:2]
    # H.264 wants even sizes
    h2, w2 = h - h % 2, w - w % 2
    writer = imageio_ffmpeg.write_frames(str(path), (w2, h2), fps=fps, macro_block_size=1, quality=7)
    writer.send(None)
    for f in frames:
        writer.send(np.ascontiguousarray(f[:h2, :w2, :3], dtype=np.uint8))
    writer.close()
    return path


def record(env: gym.Env, path: str | Path, policy: Policy | None = None, steps: int = 200, every: int = 1,
           seed: int | None = 0) -> Path:
    """Roll out ``policy`` on ``env`` and write the MP4 to ``path`` (played at real time / ``every``)."""
    frames = rollout_frames(env, policy, steps=steps, every=every, seed=seed)
    fps = int(env.metadata.get("render_fps", 60)) // max(every, 1)
    return write_mp4(frames, path, fps=max(fps, 1))
