"""Batch snapshots of the crawler: a restored batch steps on bit for bit (tiny cached reduction)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from coopt_soft_fem.simulator import SoftFemSimulator
from coopt_soft_fem.space import BASELINE, SoftCrawlerSpace
from coopt_soft_fem.task import CrawlTask
from omegaconf import OmegaConf

from coopt_core.checkpoint import load_tensors, save_tensors
from coopt_core.errors import ConfigError
from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.testing import ControllerTrainerContract

TINY_LEG = {"n_chambers": 1, "chamber_length": 10.0}  # same as conftest.TINY_LEG
DESIGNS = [BASELINE, (1, 2, 0, 3, 0, 1, 0, 0)]


def batch(mode: str = "reduced", workers: int = 1, designs: int = 2, tangent_every: int = 3):
    # 0.1 s control periods of 10 steps, tangents kept over 3 steps: a snapshot falls between two refreshes
    sim = SoftFemSimulator(leg=TINY_LEG, mode=mode, control_period=0.1, workers=workers)
    sim = sim.with_params(tangent_every=tangent_every)
    space, task = SoftCrawlerSpace(), CrawlTask(episode_seconds=0.3)
    sim.name, space.name, task.name = "soft_fem", "soft_crawler", "crawl"
    return sim.make_batch(space, DESIGNS[:designs], task, seed=0)


def trajectory(b, actions):
    return [(st.obs, st.reward, st.terminated, st.truncated, [(e.index, e.ret, e.length) for e in st.episodes])
            for st in map(b.step, actions)]


# the reduced batch is restored into two processes, past the end of its episodes (3 periods); the
# full model (slower) of one design to its episode's end
@pytest.mark.parametrize(("mode", "workers", "designs", "steps"), [("reduced", 2, 2, 3), ("full", 1, 1, 2)])
def test_a_restored_batch_steps_on_bit_for_bit(tiny_cache, tmp_path, mode, workers, designs, steps) -> None:
    rng = np.random.default_rng(0)
    b = batch(mode, designs=designs)
    b.reset()
    b.step(rng.uniform(-1, 1, (designs, 3)))
    save_tensors(tmp_path / "snapshot.pt", b.snapshot())  # what a checkpoint can hold
    actions = rng.uniform(-1, 1, (steps, designs, 3))
    expected = trajectory(b, actions)
    b.close()
    restored = batch(mode, workers, designs)
    try:
        restored.restore(load_tensors(tmp_path / "snapshot.pt"))
        got = trajectory(restored, actions)
    finally:
        restored.close()
    assert sum(len(step[4]) for step in expected) == designs
    for t, (g, e) in enumerate(zip(got, expected)):
        for a, x in zip(g[:4], e[:4]):
            np.testing.assert_array_equal(a, x, err_msg=f"step {t} after the restore")
        assert g[4] == e[4], f"episodes at step {t} after the restore"


def test_a_snapshot_of_the_other_model_kind_is_refused(tiny_cache) -> None:
    b = batch("reduced")
    b.reset()
    snapshot = b.snapshot()
    b.close()
    full = batch("full")
    try:
        full.reset()
        with pytest.raises(ConfigError, match="FullModel"):
            full.restore(snapshot)
    finally:
        full.close()


class SoftFemPPOContract(ControllerTrainerContract):
    """ppo on the tiny crawler in two worker processes (only its resume check runs here)."""

    train_steps = 2 * 3 + 2 * 2  # one 3-period episode per design, and 2 periods of the next
    timing_metrics = ("steps_per_s", "update_frac")

    def make_context(self, run_dir: Path, seed: int) -> RunContext:
        import coopt_rl.plugin
        import coopt_soft_fem.plugin

        registry = Registry(plugins=[coopt_rl.plugin, coopt_soft_fem.plugin], load_entry_points=False)
        cfg = OmegaConf.create({"trainer": {"name": "ppo", "n_steps": 4, "epochs": 1, "minibatches": 1},
                                "controller": {"name": "mlp", "hidden": [8]}})
        sim = SoftFemSimulator(leg=TINY_LEG, control_period=0.1, workers=2).with_params(tangent_every=3)
        space, task = SoftCrawlerSpace(), CrawlTask(episode_seconds=0.3)
        sim.name, space.name, task.name = "soft_fem", "soft_crawler", "crawl"
        return RunContext(cfg=cfg, space=space, simulator=sim, task=task, seed=seed,
                          np_rng=np.random.default_rng(seed), torch_gen=torch.Generator().manual_seed(seed),
                          run_dir=run_dir, registry=registry)


def test_ppo_on_soft_fem_resumes_its_kept_episodes_exactly(tiny_cache, tmp_path) -> None:
    assert SoftFemPPOContract()._resumes(tmp_path, same_designs=True, check=True)
