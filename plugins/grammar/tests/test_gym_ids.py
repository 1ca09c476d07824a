"""The gymnasium ids ``coopt/Grammar-{mujoco,pybullet}-v0``: designs, grammars, terrains, checks, vector env."""

from __future__ import annotations

from importlib import resources

import coopt_grammar  # noqa: F401  (registers the ids)
import gymnasium as gym
import numpy as np
import pytest
from coopt_grammar.grammar import GrammarError
from coopt_grammar.gym_envs import register_envs, space_for
from coopt_robot.batch import RESET_SEED_STRIDE
from gymnasium.utils.env_checker import check_env

from coopt_core.errors import ConfigError, InvalidDesignError, UnknownComponentError


@pytest.mark.parametrize("env_id", ["coopt/Grammar-mujoco-v0", "coopt/Grammar-pybullet-v0"])
def test_ids_pass_the_env_checker(env_id) -> None:
    assert env_id in register_envs()
    assert gym.spec(env_id).max_episode_steps == 1000
    env = gym.make(env_id, design=3, terrain="walls")
    check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.task.params["terrain"] == "walls" and env.unwrapped.task.height_scan
    env.close()


def test_design_forms() -> None:
    space = space_for("hexapod")
    sampled = space.sample(1, np.random.default_rng([0, 5]))[0]
    by_index = gym.make("coopt/Grammar-mujoco-v0", design=5).unwrapped
    by_json = gym.make("coopt/Grammar-mujoco-v0", design=space.to_json(sampled)).unwrapped
    by_rules = gym.make("coopt/Grammar-mujoco-v0", design=sampled.preorder()).unwrapped
    assert by_index.robot.name == by_json.robot.name == by_rules.robot.name
    default = gym.make("coopt/Grammar-mujoco-v0").unwrapped
    assert default.action_space.shape == (18,)  # N-LIMB's hexapod: 6 legs of 3 joints
    quad = gym.make("coopt/Grammar-mujoco-v0", grammar="quadruped").unwrapped
    path = resources.files("coopt_grammar") / "grammars" / "quadruped.yaml"
    from_file = gym.make("coopt/Grammar-mujoco-v0", grammar=str(path), design=0).unwrapped
    assert quad.robot.metadata["grammar"] == from_file.robot.metadata["grammar"] == "quadruped"


@pytest.mark.parametrize("kwargs, error, match", [
    ({"terain": "gaps"}, ConfigError, "no keyword 'terain'. Did you mean 'terrain'?"),
    ({"grammer": "hexapod"}, ConfigError, "Did you mean 'grammar'?"),
    ({"terrain": "gap"}, UnknownComponentError, "Did you mean 'gaps'?"),
    ({"grammar": "hexapd"}, GrammarError, "Did you mean 'hexapod'?"),
    ({"design": {"grammar": "hexapod", "rulez": []}}, InvalidDesignError, "got 'rulez'. Did you mean 'rules'?"),
    ({"design": -1}, ConfigError, "sample index"),
    ({"design": ["hexapod", "small_body"]}, InvalidDesignError, "hexapod"),
    ({"max_steps": 10}, ConfigError, "max_episode_steps"),
])
def test_bad_keywords_are_named(kwargs, error, match) -> None:
    with pytest.raises(error, match=match):
        gym.make("coopt/Grammar-mujoco-v0", **kwargs)


def test_vector_env_of_different_designs_steps_as_single_envs() -> None:
    """A hexapod and a quadruped in one padded batch give each single env's numbers."""
    designs = [0, 2]
    envs = gym.make_vec("coopt/Grammar-mujoco-v0", vectorization_mode="vector_entry_point", designs=designs, seed=1,
                        workers=1, max_episode_steps=30)
    sizes = envs.unwrapped.act_mask.sum(axis=1)
    assert envs.num_envs == 2 and sizes[0] != sizes[1]
    actions = np.random.default_rng(1).uniform(-1, 1, (30, 2, envs.single_action_space.shape[0])).astype(np.float32)
    obs, _ = envs.reset(seed=1)
    batch = [(obs, None, None, None, {})] + [envs.step(a) for a in actions]
    for i, design in enumerate(designs):
        env = gym.make("coopt/Grammar-mujoco-v0", design=design, max_episode_steps=30)
        n_obs, n_act = env.observation_space.shape[0], env.action_space.shape[0]
        assert (n_obs, n_act) == (envs.unwrapped.obs_mask[i].sum(), sizes[i])
        obs, _ = env.reset(seed=1 + RESET_SEED_STRIDE * i)
        np.testing.assert_array_equal(obs, batch[0][0][i, :n_obs])
        for t, a in enumerate(actions, 1):
            obs, reward, terminated, truncated, _ = env.step(a[i, :n_act])
            b_obs, b_reward, b_term, b_trunc, info = batch[t]
            assert (terminated, truncated) == (b_term[i], b_trunc[i])
            assert reward == pytest.approx(b_reward[i], abs=1e-5)
            last = info["final_obs"][i] if terminated or truncated else b_obs[i]
            np.testing.assert_allclose(obs, last[:n_obs], atol=1e-5)
            assert not last[n_obs:].any()
            if terminated or truncated:
                break
        assert truncated or terminated
    envs.close()
