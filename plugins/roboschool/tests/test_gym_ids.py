"""The gymnasium ids ``coopt/{Hopper,Walker,Ant}-{mujoco,pybullet}-v0``: episode length, keywords, vector env."""

from __future__ import annotations

import coopt_roboschool  # noqa: F401  (registers the ids)
import gymnasium as gym
import numpy as np
import pytest
from coopt_roboschool.gym_envs import register_envs
from coopt_roboschool.spaces import HopperSpace
from coopt_robot.batch import RESET_SEED_STRIDE
from gymnasium.utils.env_checker import check_env

from coopt_core.errors import ConfigError, CooptError
from coopt_core.gym_vector import NO_LIMIT, DesignBatchVectorEnv


def test_every_id_declares_the_episode_length() -> None:
    ids = register_envs()
    assert len(ids) == 6
    for env_id in ids:
        assert gym.spec(env_id).max_episode_steps == 1000
        assert gym.spec(env_id).vector_entry_point is not None


@pytest.mark.parametrize("env_id", register_envs())
def test_every_id_passes_the_env_checker(env_id) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def _time_limits(env: gym.Env) -> int:
    n = 0
    while isinstance(env, gym.Wrapper):
        n += isinstance(env, gym.wrappers.TimeLimit)
        env = env.env
    return n


def _steps_until_done(env: gym.Env, limit: int) -> tuple[int, bool, bool]:
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for t in range(1, limit + 1):
        _, _, terminated, truncated, _ = env.step(zero)
        if terminated or truncated:
            return t, terminated, truncated
    return limit, False, False


def test_one_time_limit_ends_episodes_at_max_episode_steps() -> None:
    """gymnasium's TimeLimit is the only limit: the env's task has none that could end an episode first."""
    env = gym.make("coopt/Ant-mujoco-v0")
    assert _time_limits(env) == 1 and env.spec.max_episode_steps == 1000
    assert env.unwrapped.task.max_steps == NO_LIMIT
    short = gym.make("coopt/Ant-mujoco-v0", max_episode_steps=7)
    assert _time_limits(short) == 1 and short.spec.max_episode_steps == 7
    assert _steps_until_done(short, 20) == (7, False, True)  # the resting Ant stays alive
    unlimited = gym.make("coopt/Ant-mujoco-v0", max_episode_steps=-1)
    assert _time_limits(unlimited) == 0 and unlimited.unwrapped.task.max_steps == NO_LIMIT
    envs = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.make_vec("coopt/Ant-mujoco-v0", vectorization_mode="vector_entry_point", max_episode_steps=7, workers=1))
    envs.reset(seed=0)
    for t in range(1, 8):
        _, _, terminated, truncated, info = envs.step(np.zeros((1, 8), dtype=np.float32))
        assert not terminated[0] and truncated[0] == (t == 7)
    assert info["final_info"]["episode_length"][0] == info["episode"]["l"][0] == 7
    assert info["final_info"]["episode_return"][0] == pytest.approx(info["episode"]["r"][0])
    with pytest.raises(ConfigError, match="max_episode_steps"):
        gym.make("coopt/Ant-mujoco-v0", max_steps=500)


@pytest.mark.parametrize("kwargs, match", [
    ({"terain": "incline"}, "no keyword 'terain'. Did you mean 'terrain'?"),
    ({"desing": None}, "no keyword 'desing'. Did you mean 'design'?"),
    ({"design": {**HopperSpace().to_json(HopperSpace().default()), "torso_lenght": 0.5}},
     "no parameter 'torso_lenght'. Did you mean 'torso_length'?"),
])
def test_misspelt_keywords_are_named(kwargs, match) -> None:
    with pytest.raises(CooptError, match=match):
        gym.make("coopt/Hopper-mujoco-v0", **kwargs)
    with pytest.raises(CooptError, match=match):
        gym.make_vec("coopt/Hopper-mujoco-v0", vectorization_mode="vector_entry_point", **kwargs)


def test_vector_env_steps_the_batch_as_single_envs_step() -> None:
    """Two Hopper designs: the batch through gymnasium's vector API gives each single env's numbers."""
    space = HopperSpace()
    designs = [space.default(), space.default() * 1.1]
    envs = gym.make_vec("coopt/Hopper-mujoco-v0", vectorization_mode="vector_entry_point", designs=designs, seed=3,
                        workers=1)
    assert isinstance(envs.unwrapped, DesignBatchVectorEnv) and envs.num_envs == 2
    actions = np.random.default_rng(0).uniform(-1, 1, (40, 2, 3)).astype(np.float32)
    obs, _ = envs.reset(seed=3)
    batch = [(obs, None, None, None, {})] + [envs.step(a) for a in actions]
    ended = 0
    for i, design in enumerate(designs):
        env = gym.make("coopt/Hopper-mujoco-v0", design=design)
        obs, _ = env.reset(seed=3 + RESET_SEED_STRIDE * i)
        np.testing.assert_array_equal(obs, batch[0][0][i])
        for t, a in enumerate(actions, 1):
            obs, reward, terminated, truncated, _ = env.step(a[i])
            b_obs, b_reward, b_term, b_trunc, info = batch[t]
            assert (terminated, truncated) == (b_term[i], b_trunc[i])
            assert reward == pytest.approx(b_reward[i], abs=1e-5)
            if terminated:  # the batch has reset this design; its last observation is in the infos
                np.testing.assert_allclose(obs, info["final_obs"][i], atol=1e-6)
                assert info["_final_info"][i] and info["final_info"]["episode_length"][i] == t
                ended += 1
                break
            np.testing.assert_allclose(obs, b_obs[i], atol=1e-6)
    assert ended == 2  # both Hoppers fell under random actions
    envs.close()


def test_vector_env_checks_its_designs() -> None:
    d = HopperSpace().default()
    envs = gym.make_vec("coopt/Hopper-mujoco-v0", num_envs=3, vectorization_mode="vector_entry_point", design=d)
    assert envs.num_envs == 3 and envs.unwrapped.spec.max_episode_steps == 1000
    envs.close()
    with pytest.raises(ConfigError, match="num_envs=3 but 2 designs"):
        gym.make_vec("coopt/Hopper-mujoco-v0", num_envs=3, vectorization_mode="vector_entry_point", designs=[d, d])
