"""The gymnasium id ``coopt/SoftCrawler-v0``: checks, keywords, episode length, vector env."""

from __future__ import annotations

import coopt_soft_fem  # noqa: F401  (registers the id)
import gymnasium as gym
import numpy as np
import pytest
from coopt_soft_fem.gym_envs import ENV_ID, register_envs
from gymnasium.utils.env_checker import check_env

from coopt_core.errors import ConfigError, InvalidDesignError

DESIGNS = [(1, 1, 0, 0, 2, 2, 0, 0), (1, 0, 2, 0, 3, 0, 0, 0)]


def test_id_passes_the_env_checker_and_declares_its_episode_length() -> None:
    assert register_envs() == [ENV_ID] and gym.spec(ENV_ID).max_episode_steps == 20
    env = gym.make(ENV_ID, design=DESIGNS[1])
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == 20
    full = gym.make(ENV_ID, mode="full").unwrapped
    assert type(full.model).__name__ == "FullModel"


def test_time_limit_ends_the_episode() -> None:
    env = gym.make(ENV_ID, max_episode_steps=2)
    env.reset(seed=0)
    assert env.step(np.full(3, 45.0, dtype=np.float32))[3:4] == (False,)
    assert env.step(np.full(3, 45.0, dtype=np.float32))[3:4] == (True,)


@pytest.mark.parametrize("kwargs, error, match", [
    ({"mode": "ful"}, ConfigError, "Did you mean 'full'?"),
    ({"forward_angel": 10.0}, ConfigError, "no keyword 'forward_angel'. Did you mean 'forward_angle'?"),
    ({"desgn": DESIGNS[0]}, ConfigError, "Did you mean 'design'?"),
    ({"episode_seconds": 5.0}, ConfigError, "max_episode_steps"),
    ({"design": (1, 0, 0, 0, 0, 0, 0, 0)}, InvalidDesignError, "has 1 legs"),
    ({"render_mode": "rgb_array"}, ConfigError, "does not render"),
])
def test_bad_keywords_are_named(kwargs, error, match) -> None:
    with pytest.raises(error, match=match):
        gym.make(ENV_ID, **kwargs)


def test_vector_env_steps_as_single_envs() -> None:
    """Two designs stepped by the soft_fem batch, with actions in kPa as for one env, give each env's numbers."""
    envs = gym.make_vec(ENV_ID, vectorization_mode="vector_entry_point", designs=DESIGNS, seed=0, workers=1)
    assert envs.num_envs == 2 and envs.single_action_space.high[0] == 90.0
    actions = np.random.default_rng(0).uniform(0, 90, (3, 2, 3)).astype(np.float32)
    obs, _ = envs.reset(seed=0)
    batch = [envs.step(a) for a in actions]
    for i, design in enumerate(DESIGNS):
        env = gym.make(ENV_ID, design=design)
        np.testing.assert_array_equal(env.reset(seed=0)[0], obs[i])
        for a, (b_obs, b_reward, b_term, b_trunc, _) in zip(actions, batch):
            o, r, term, trunc, _ = env.step(a[i])
            np.testing.assert_allclose(o, b_obs[i], atol=1e-6)
            assert r == pytest.approx(b_reward[i], rel=1e-5, abs=1e-6) and r != 0.0
            assert (term, trunc) == (b_term[i], b_trunc[i]) == (False, False)
    envs.close()
