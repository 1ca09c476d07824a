"""Batch snapshots of the ``pybullet`` simulator: bit for bit into the same cut, to within rounding into another."""

from __future__ import annotations

import numpy as np
import pytest
from coopt_pybullet.simulator import PybulletSimulator
from coopt_roboschool.spaces import AntSpace, HopperSpace
from coopt_robot.locomotion import LocomotionTask

from coopt_core.checkpoint import load_tensors, save_tensors


def named(obj, name):
    obj.name = name
    return obj


@pytest.mark.parametrize("space_class", [HopperSpace, AntSpace])
@pytest.mark.parametrize(("before", "after"), [(1, 1), (2, 2), (1, 2)], ids=["same_cut", "same_cut_process",
                                                                          "other_cut"])
def test_a_restored_batch_continues_the_episodes(tmp_path, space_class, before, after) -> None:
    space = named(space_class(), space_class.__name__.lower())
    designs = space.sample(3, np.random.default_rng(3))
    task = named(LocomotionTask(max_steps=12), "locomotion")

    def make(workers: int):
        sim = named(PybulletSimulator(workers=workers, executor="process" if workers > 1 else "inline"), "pybullet")
        return sim.make_batch(space, designs, task, seed=1)

    batch = make(before)
    rng = np.random.default_rng(0)
    batch.reset()
    for _ in range(7):
        batch.step(rng.uniform(-1, 1, (3, batch.act_dim)))
    save_tensors(tmp_path / "snapshot.pt", batch.snapshot())
    actions = rng.uniform(-1, 1, (10, 3, batch.act_dim))
    expected = [batch.step(a) for a in actions]
    batch.close()
    restored = make(after)
    try:
        restored.restore(load_tensors(tmp_path / "snapshot.pt"))
        got = [restored.step(a) for a in actions]
    finally:
        restored.close()
    for g, e in zip(got, expected):
        np.testing.assert_allclose(g.obs, e.obs, atol=1e-5)
        np.testing.assert_allclose(g.reward, e.reward, atol=1e-5)
        np.testing.assert_array_equal(g.terminated | g.truncated, e.terminated | e.truncated)
        assert [(x.index, x.length) for x in g.episodes] == [(x.index, x.length) for x in e.episodes]
    assert sum(len(e.episodes) for e in expected) >= 3  # every episode ended after the snapshot
    if before == after:  # the world's file restores what the engine's API does not hand over
        for t, (g, e) in enumerate(zip(got, expected)):
            for name in ("obs", "reward", "terminated", "truncated", "final_obs"):
                np.testing.assert_array_equal(getattr(g, name), getattr(e, name), err_msg=f"{name} at step {t}")
            assert [(x.index, x.ret, x.length) for x in g.episodes] == [(x.index, x.ret, x.length) for x in e.episodes]
