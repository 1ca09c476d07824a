"""The device batch (``sim.tensors=true``): tensors in and out, and PPO's numbers equal the numpy batch's."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from coopt_mjwarp.simulator import MjwarpSimulator
from coopt_rl.policy import GaussianMLPPolicy
from coopt_rl.ppo import PPO, PPOConfig
from coopt_roboschool.spaces import HopperSpace
from coopt_robot.locomotion import LocomotionTask

from coopt_core.batch import DesignBatchEnv, PaddedBatchEnv

STEPS = 24


def _batch(tensors: bool) -> DesignBatchEnv:
    """Two Hopper designs with short episodes (some end inside a rollout), padded as PPO pads."""
    space = HopperSpace()
    designs = space.sample(2, np.random.default_rng(0))
    sim = MjwarpSimulator(device="cpu", tensors=tensors)
    batch = sim.make_batch(space, designs, LocomotionTask(max_steps=10), seed=0)
    return PaddedBatchEnv(batch, batch.obs_dim + 2, batch.act_dim + 1)


def _rollout(tensors: bool, monkeypatch: pytest.MonkeyPatch | None = None) -> tuple[dict, list, DesignBatchEnv]:
    env = _batch(tensors)
    policy = GaussianMLPPolicy(env.obs_dim, env.act_dim, env.features.shape[1], hidden=(16,),
                               generator=torch.Generator().manual_seed(1))
    learner = PPO(policy, PPOConfig(n_steps=STEPS), torch.Generator().manual_seed(2))
    learner.attach(env, seed=3)
    if monkeypatch is not None:
        def no_host(*_: object, **__: object) -> None:
            raise AssertionError("a device batch's step copied a tensor to numpy")

        monkeypatch.setattr(torch.Tensor, "numpy", no_host)
    ro, episodes = learner.collect(STEPS)
    if monkeypatch is not None:
        monkeypatch.undo()
    env.close()
    return {k: v.clone() for k, v in vars(ro).items()}, episodes, env


def test_device_batch_returns_tensors_on_its_device() -> None:
    env = _batch(True)
    try:
        assert env.device == torch.device("cpu")
        obs = env.reset(seed=0)
        assert isinstance(obs, torch.Tensor) and obs.shape == (2, env.obs_dim)
        seen_episode = False
        for _ in range(12):
            st = env.step(torch.zeros(2, env.act_dim))
            for name in ("obs", "reward", "terminated", "truncated", "final_obs"):
                value = getattr(st, name)
                assert isinstance(value, torch.Tensor) and value.device == env.device, name
            assert st.obs.shape == (2, env.obs_dim) and st.obs.dtype == torch.float32
            assert not st.obs[:, -2:].any()  # the padding PaddedBatchEnv added with torch
            seen_episode |= bool(st.episodes)
        assert seen_episode  # max_steps=10: every design ended an episode
        st = env.step(np.zeros((2, env.act_dim)))  # numpy actions are taken too
        assert isinstance(st.obs, torch.Tensor)
        with pytest.raises(ValueError, match="shape"):
            env.step(torch.zeros(2, env.act_dim + 1))
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros((3, env.act_dim)))
    finally:
        env.close()
    numpy_env = _batch(False)
    try:
        assert numpy_env.device is None
        numpy_env.reset(seed=0)
        st = numpy_env.step(torch.zeros(2, numpy_env.act_dim))  # a tensor is copied to the host
        assert isinstance(st.obs, np.ndarray) and isinstance(st.reward, np.ndarray)
        with pytest.raises(ValueError, match="shape"):
            numpy_env.step(torch.zeros(2, numpy_env.act_dim + 1))
    finally:
        numpy_env.close()


def test_ppo_rollout_on_the_device_batch_equals_the_numpy_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    want, want_episodes, _ = _rollout(False)
    got, got_episodes, _ = _rollout(True, monkeypatch)
    assert want_episodes and got_episodes == want_episodes
    for name, value in want.items():
        torch.testing.assert_close(got[name], value, rtol=0, atol=0, msg=name)


@pytest.mark.parametrize("tensors", [False, True], ids=["numpy", "device"])
def test_a_restored_batch_continues_its_episodes_bit_for_bit(tensors: bool, tmp_path) -> None:
    """A snapshot taken mid-episode (through a checkpoint file) restores into a fresh batch, which then
    steps as the snapshotted one did, on either path; an episode ends in the compared steps."""
    from coopt_core.checkpoint import load_tensors, save_tensors

    def host(x):
        return x.cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)

    rng = np.random.default_rng(0)
    env = _batch(tensors)
    try:
        env.reset(seed=0)
        for _ in range(4):
            env.step(rng.uniform(-1, 1, (2, env.act_dim)))
        save_tensors(tmp_path / "snapshot.pt", env.snapshot())
        actions = rng.uniform(-1, 1, (12, 2, env.act_dim))
        expected = [env.step(a) for a in actions]
    finally:
        env.close()
    assert any(st.episodes for st in expected)
    restored = _batch(tensors)
    try:
        restored.restore(load_tensors(tmp_path / "snapshot.pt"))
        for t, (a, want) in enumerate(zip(actions, expected)):
            got = restored.step(a)
            for name in ("obs", "reward", "terminated", "truncated", "final_obs"):
                np.testing.assert_array_equal(host(getattr(got, name)), host(getattr(want, name)),
                                              err_msg=f"{name} at step {t} after the restore")
            assert got.episodes == want.episodes, t
    finally:
        restored.close()


def test_a_damaged_snapshot_is_refused_in_words() -> None:
    from coopt_core.errors import ConfigError

    env = _batch(True)
    try:
        env.reset(seed=0)
        env.step(np.zeros((2, env.act_dim)))
        snapshot = env.snapshot()
        robot = snapshot["designs"][0]["engine"]
        robot["robot"]["qpos"] = robot["robot"]["qpos"][:, :1]  # another robot's joints
        with pytest.raises(ConfigError, match=r"MuJoCo Warp robot 0 of the shard holds an array of shape \(1, 1\)"):
            env.restore(snapshot)
        del snapshot["designs"][1]["engine"]["device_task"]
        robot["robot"]["qpos"] = env.snapshot()["designs"][0]["engine"]["robot"]["qpos"]
        with pytest.raises(ConfigError, match=r"robot 1 \(mjwarp\) lacks 'device_task'"):
            env.restore(snapshot)
    finally:
        env.close()
