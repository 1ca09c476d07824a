"""Batch snapshots of gymnasium envs (``SnapshotEnv``): a restored batch steps on bit for bit, on any executor."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from coopt_core.batch import SnapshotEnv
from coopt_core.checkpoint import load_tensors, save_tensors
from coopt_core.design_space import BoxDesignSpace
from coopt_core.errors import ConfigError
from coopt_core.simulator import EpisodicSimulator
from coopt_core.task import Task


class Drift(gym.Env):
    """A noisy random walk: every step draws from ``np_random``, and episodes end at random lengths."""

    def __init__(self, scale: float) -> None:
        self.scale = float(scale)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.normal()), 0
        return np.array([self.x, self.t], np.float32), {}

    def step(self, action):
        self.x += self.scale * (float(action[0]) + float(self.np_random.normal()))
        self.t += 1
        done = bool(self.np_random.uniform() < 0.15)
        return np.array([self.x, self.t], np.float32), -self.x**2, done, self.t >= 8, {}


class SnapshotDrift(SnapshotEnv, Drift):
    def snapshot_state(self) -> dict[str, Any]:
        return {"x": self.x, "t": self.t}

    def restore_state(self, state: dict[str, Any]) -> None:
        self.x, self.t = float(state["x"]), int(state["t"])


class DriftSim(EpisodicSimulator):
    accepts = ("continuous",)
    name = "drift"
    snapshots = True

    def _make_env(self, space, design, task, seed):
        return (SnapshotDrift if self.snapshots else Drift)(scale=0.1 + float(design[0]))


SPACE = BoxDesignSpace(["scale"], [0.0], [1.0])
SPACE.name = "drift_box"
DESIGNS = [np.array([v]) for v in (0.1, 0.5, 0.9, 0.3, 0.7)]


def batch(executor: str, workers: int, snapshots: bool = True):
    sim = DriftSim(executor=executor, workers=workers)
    sim.snapshots = snapshots
    return sim.make_batch(SPACE, DESIGNS, Task(), seed=4)


def trajectory(b, actions):
    return [(st.obs, st.reward, st.terminated, st.truncated, [(e.index, e.ret, e.length) for e in st.episodes])
            for st in map(b.step, actions)]


@pytest.mark.parametrize(("before", "after"), [(("inline", 1), ("process", 2)), (("process", 3), ("inline", 2))],
                         ids=["inline_to_process", "process_to_inline"])
def test_a_restored_batch_of_snapshot_envs_steps_on_bit_for_bit(tmp_path, before, after) -> None:
    rng = np.random.default_rng(0)
    b = batch(*before)
    b.reset()
    for _ in range(5):
        b.step(rng.uniform(-1, 1, (5, 1)))
    save_tensors(tmp_path / "snapshot.pt", b.snapshot())  # what a checkpoint can hold
    actions = rng.uniform(-1, 1, (12, 5, 1))
    expected = trajectory(b, actions)
    b.close()
    restored = batch(*after)
    try:
        restored.restore(load_tensors(tmp_path / "snapshot.pt"))
        got = trajectory(restored, actions)
    finally:
        restored.close()
    assert sum(len(step[4]) for step in expected) >= 5  # episodes end and reset (from np_random) after the snapshot
    for t, (g, e) in enumerate(zip(got, expected)):
        for a, x in zip(g[:4], e[:4]):
            np.testing.assert_array_equal(a, x, err_msg=f"step {t} after the restore")
        assert g[4] == e[4], f"episodes at step {t} after the restore"


def test_envs_that_are_no_snapshot_env_give_no_snapshot_and_refuse_one() -> None:
    b = batch("inline", 1)
    b.reset()
    snapshot = b.snapshot()
    b.close()
    plain = batch("inline", 1, snapshots=False)
    try:
        plain.reset()
        assert plain.snapshot() is None
        with pytest.raises(ConfigError, match="must all be SnapshotEnv"):
            plain.restore(snapshot)
    finally:
        plain.close()
