"""Obstacles resampled during training: every batch of a resampling task draws its own layout."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from coopt_mujoco.simulator import MujocoSimulator  # noqa: E402
from coopt_roboschool.spaces import HopperSpace  # noqa: E402
from coopt_robot.locomotion import LocomotionTask  # noqa: E402

from coopt_core.config import compose_run_config  # noqa: E402
from coopt_core.runner import build_context  # noqa: E402


def named(obj, name):
    obj.name = name
    return obj


def _hfield(batch) -> np.ndarray:
    model = batch.executor.workers[0].runner.shard.compiled[0].model
    return model.hfield_data.reshape(model.hfield_nrow[0], model.hfield_ncol[0]).copy()


def _terrain(batch):
    return batch.executor.workers[0].runner.terrain


def _batch(task, seed):
    space = named(HopperSpace(), "hopper")
    sim = named(MujocoSimulator(executor="inline"), "mujoco")
    return sim.make_batch(space, [space.default()] * 2, named(task, "locomotion"), seed=seed)


def test_each_batch_of_a_resampling_task_has_its_own_gaps_and_the_model_holds_them() -> None:
    task = LocomotionTask(terrain="gaps", resample_terrain=True, max_steps=20)
    fields = {}
    for seed in (0, 1, 0):
        b = _batch(task, seed)
        try:
            h = _hfield(b)
            # MuJoCo stores heights normalised to the field's range: compare the gap pattern
            # the heights the runner scans are the heights MuJoCo simulates
            assert np.array_equal(h.T < 0.5, _terrain(b).heights < -1.0)
            assert all(w.runner.terrain is _terrain(b) for w in b.executor.workers)
            fields.setdefault(seed, []).append(_terrain(b).heights)
        finally:
            b.close()
    assert not np.array_equal(fields[0][0], fields[1][0])  # a new layout per batch seed
    assert np.array_equal(fields[0][0], fields[0][1])  # reproducible from the seed
    fixed = LocomotionTask(terrain="gaps", max_steps=20, terrain_params={"seed": 3})
    for seed in (0, 1):
        b = _batch(fixed, seed)
        assert _terrain(b) is fixed.terrain_obj
        b.close()
    flat = LocomotionTask(terrain="flat_field", resample_terrain=True)
    assert not flat.resamples_terrain and flat.terrain_for(5) is flat.terrain_obj


@pytest.mark.parametrize("resample", [True, False])
def test_trainer_starts_a_new_batch_once_per_episode_length_when_the_task_resamples(tmp_path, resample) -> None:
    cfg = compose_run_config(["+space=hopper", "+sim=mujoco", "+trainer=ppo", "budget=smoke", "progress=false",
                              "threads=1", "sim.executor=inline", "task.terrain=gaps", "task.max_steps=30",
                              f"task.resample_terrain={str(resample).lower()}", "trainer.n_steps=16"])
    ctx = build_context(cfg, tmp_path)
    trainer = ctx.make("trainer")
    trainer.setup(ctx)
    designs = [ctx.space.default()] * 2
    layouts, envs = [], []
    for _ in range(4):  # 16 steps per design each: a new batch after every second call when resampling
        trainer.train(designs, 32)
        envs.append(trainer.env)
        layouts.append(_terrain(trainer.env).heights)
    if resample:
        assert envs[0] is envs[1] and envs[1] is not envs[2] and envs[2] is envs[3]
        assert not np.array_equal(layouts[0], layouts[2])
    else:
        assert all(e is envs[0] for e in envs)
    trainer._close_env()


def test_gym_env_of_a_resampling_task_draws_new_gaps_each_episode_reproducibly() -> None:
    import coopt_roboschool  # noqa: F401
    import gymnasium as gym

    env = gym.make("coopt/Hopper-mujoco-v0", design=None, terrain="gaps", resample_terrain=True)
    runner = env.unwrapped.runner
    env.reset(seed=4)
    first = runner.terrain.heights
    env.reset()
    second = runner.terrain.heights
    env.reset(seed=4)
    assert not np.array_equal(first, second) and np.array_equal(runner.terrain.heights, first)
    model = runner.shard.compiled[0].model
    h = model.hfield_data.reshape(model.hfield_nrow[0], model.hfield_ncol[0])
    assert np.array_equal(h.T < 0.5, first < -1.0)  # the physics uses the drawn layout
    env.close()


def test_a_resample_terrain_that_is_not_a_boolean_is_a_config_error() -> None:
    from coopt_core.errors import ConfigError

    with pytest.raises(ConfigError, match="task.resample_terrain must be true or false; got 'sometimes'"):
        LocomotionTask(terrain="gaps", resample_terrain="sometimes")
