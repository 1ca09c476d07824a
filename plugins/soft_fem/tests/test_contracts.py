"""The trainer and algorithm contracts of the core on ``sac``, ``soft_coopt`` and ``expert_gait``.

Everything runs on the 1-chamber leg of the tiny reduction that ``tiny_cache`` builds, with episodes
of a few control periods.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from coopt_soft_fem.simulator import SoftFemSimulator
from coopt_soft_fem.space import SoftCrawlerSpace
from coopt_soft_fem.task import CrawlTask
from omegaconf import OmegaConf

from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.testing import AlgorithmContract, ControllerTrainerContract

TINY_LEG = {"n_chambers": 1, "chamber_length": 10.0}  # the leg of conftest.tiny_cache
TINY_SAC = {"name": "sac", "hidden": [16], "batch_size": 8, "learning_starts": 8, "buffer_size": 256}


class TestSACTrainer(ControllerTrainerContract):
    train_steps = 2 * 2 * 3  # two 3-step episodes per design: updates start within the first call

    @pytest.fixture(autouse=True)
    def _cache(self, tiny_cache):
        yield

    def make_context(self, run_dir: Path, seed: int) -> RunContext:
        import coopt_soft_fem.plugin

        space, sim, task = SoftCrawlerSpace(), SoftFemSimulator(leg=TINY_LEG, control_period=0.2), CrawlTask(0.6)
        space.name, sim.name, task.name = "soft_crawler", "soft_fem", "crawl"
        return RunContext(cfg=OmegaConf.create({"trainer": TINY_SAC}), space=space, simulator=sim, task=task,
                          seed=seed, np_rng=np.random.default_rng(seed), torch_gen=torch.Generator().manual_seed(seed),
                          run_dir=run_dir, registry=Registry(plugins=[coopt_soft_fem.plugin], load_entry_points=False))


class SoftFemAlgorithmContract(AlgorithmContract):
    @pytest.fixture(scope="class")
    @classmethod
    def registry(cls, tiny_cache) -> Registry:
        return Registry()


# the tiny leg, 3 control periods of 0.2 s an episode, in this process
TINY_RUN = ["+space=soft_crawler", "budget=smoke", "+sim.leg.n_chambers=1", "+sim.leg.chamber_length=10.0",
            "sim.control_period=0.2", "sim.executor=inline", "task.episode_seconds=0.6"]


class TestSoftCoopt(SoftFemAlgorithmContract):
    def overrides(self, tmp_dir: Path) -> list[str]:
        return [*TINY_RUN, "trainer.hidden=[16]", "trainer.batch_size=8", "trainer.learning_starts=8",
                "trainer.buffer_size=256", "algorithm.total_steps=24", "algorithm.steps_per_iter=6",
                "algorithm.designs_per_iter=2"]


class TestExpertGait(SoftFemAlgorithmContract):
    def overrides(self, tmp_dir: Path) -> list[str]:
        return [*TINY_RUN, "+algorithm=expert_gait", "algorithm.phase_start=0", "algorithm.phase_stop=90",
                "algorithm.phase_step=45"]
