import gymnasium as gym
import numpy as np
import pytest

from coopt_core import SerialDesignBatchEnv


class Counter(gym.Env):
    """Observation of size ``n`` counting steps; reward 1 per step; ends after ``horizon`` steps."""

    def __init__(self, n: int, horizon: int, blow_up_at: int | None = None) -> None:
        self.n, self.horizon, self.blow_up_at = n, horizon, blow_up_at
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)
        self.action_space = gym.spaces.Box(-2.0, 2.0, (n,), np.float32)
        self.last_action = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(self.n, np.float32), {}

    def step(self, action):
        self.last_action = np.asarray(action)
        self.t += 1
        obs = np.full(self.n, self.t, np.float32)
        if self.blow_up_at is not None and self.t == self.blow_up_at:
            obs[:] = np.nan
        return obs, 1.0, False, self.t >= self.horizon, {}


def make(envs):
    return SerialDesignBatchEnv(envs, designs=list(range(len(envs))), features=[np.zeros(1)] * len(envs))


def test_padding_masks_and_action_scaling():
    envs = [Counter(2, 5), Counter(3, 5)]
    batch = make(envs)
    assert batch.obs_mask.tolist() == [[True, True, False], [True, True, True]]
    obs = batch.reset(seed=0)
    assert obs.shape == (2, 3)
    res = batch.step(np.array([[1.0, -1.0, 0.7], [0.0, 0.5, 1.0]]))
    np.testing.assert_allclose(envs[0].last_action, [2.0, -2.0])  # [-1, 1] -> the env's bounds, padding ignored
    np.testing.assert_allclose(envs[1].last_action, [0.0, 1.0, 2.0])
    assert res.obs[0].tolist() == [1, 1, 0] and res.obs[1].tolist() == [1, 1, 1]


def test_auto_reset_and_per_design_returns():
    batch = make([Counter(1, 2), Counter(1, 3)])
    batch.reset(seed=0)
    finished = []
    for _ in range(6):
        res = batch.step(np.zeros((2, 1)))
        finished += [(e.index, e.ret, e.length) for e in res.episodes]
        for e in res.episodes:
            assert res.final_obs[e.index, 0] == e.length and res.obs[e.index, 0] == 0  # reset after the end
    assert sorted(finished) == [(0, 2.0, 2), (0, 2.0, 2), (0, 2.0, 2), (1, 3.0, 3), (1, 3.0, 3)]


def test_unstable_state_ends_episode_flagged():
    batch = make([Counter(1, 10, blow_up_at=3)])
    batch.reset(seed=0)
    eps = []
    for _ in range(3):
        res = batch.step(np.zeros((1, 1)))
        eps += res.episodes
        assert np.all(np.isfinite(res.obs)) and np.all(np.isfinite(res.final_obs))
    assert len(eps) == 1 and eps[0].unstable and eps[0].length == 3
    assert res.terminated[0] and not res.truncated[0]


def test_a_batch_in_processes_steps_the_same_numbers_as_in_this_process(example_registry):
    from coopt_pendulum_example.plugin import SwingUp
    from coopt_pendulum_example.simulator import PendulumSimulator
    from coopt_pendulum_example.space import PendulumArmSpace

    from coopt_core import ShardedDesignBatchEnv
    from coopt_core.executor import InlineExecutor, ProcessExecutor

    space, sim, task = PendulumArmSpace(), PendulumSimulator(workers=1), SwingUp(horizon=7)
    space.name, sim.name, task.name = "pendulum_arm", "pendulum", "swing_up"
    designs = space.sample(5, np.random.default_rng(0))
    serial = sim.make_batch(space, designs, task, seed=3)
    processes = PendulumSimulator(executor="process", workers=2)
    processes.name = "pendulum"
    sharded = processes.make_batch(space, list(designs), task, seed=3)
    assert isinstance(sharded, ShardedDesignBatchEnv) and [s.stop for s in sharded.slices] == [2, 5]
    assert isinstance(serial.executor, InlineExecutor) and isinstance(sharded.executor, ProcessExecutor)
    try:
        assert np.array_equal(serial.obs_mask, sharded.obs_mask) and np.array_equal(serial.features, sharded.features)
        assert np.array_equal(serial.reset(), sharded.reset())
        actions = np.random.default_rng(1).uniform(-1, 1, (20, 5, 1))
        for a in actions:  # crosses two auto-resets
            x, y = serial.step(a), sharded.step(a)
            for field in ("obs", "reward", "terminated", "truncated", "final_obs"):
                assert np.array_equal(getattr(x, field), getattr(y, field)), field
            assert x.episodes == y.episodes
        assert np.array_equal(serial.reset(seed=11), sharded.reset(seed=11))
    finally:
        sharded.close()
    single = processes.make_batch(space, list(designs[:1]), task, seed=3)
    assert isinstance(single.executor, InlineExecutor)  # one design: no process
    single.close()


def test_an_env_without_a_bounded_box_action_space_is_refused():
    import gymnasium as gym

    from coopt_core.batch import EnvWorker
    from coopt_core.errors import IncompatibleComponentsError

    class Choice(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (2,))
        action_space = gym.spaces.Discrete(3)

    class Unbounded(Choice):
        action_space = gym.spaces.Box(-np.inf, np.inf, (1,))

    for env in (Choice(), Unbounded()):
        with pytest.raises(IncompatibleComponentsError, match="finite low and high"):
            EnvWorker([env])
