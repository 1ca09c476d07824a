"""The trainer and algorithm contracts of the core on ``ppo``, ``cmaes`` and ``bayesopt`` (toy problems)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from omegaconf import DictConfig, OmegaConf
from rl_toys import SMALL_MLP, SMALL_PPO, PointMass, ToySim, make_ctx, toy_space

from coopt_core.batch import SnapshotEnv
from coopt_core.hookspecs import Register, hookimpl
from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.testing import AlgorithmContract, ControllerTrainerContract


class SnapshotPointMass(SnapshotEnv, PointMass):
    """The toy's point mass, whose batches snapshot (:class:`~coopt_core.batch.SnapshotEnv`)."""

    def snapshot_state(self) -> dict[str, Any]:
        return {"x": self.x, "v": self.v, "t": self.t}

    def restore_state(self, state: dict[str, Any]) -> None:
        self.x, self.v, self.t = float(state["x"]), float(state["v"]), int(state["t"])


class SnapshotToySim(ToySim):
    """The toy simulator on :class:`SnapshotPointMass`."""

    def _make_env(self, space, design, task, seed):
        return SnapshotPointMass(horizon=20, design_cost=1.0, design=design)


def snapshot_ctx(run_dir: Path, cfg: dict[str, Any], seed: int) -> RunContext:
    """:func:`rl_toys.make_ctx` on :class:`SnapshotToySim`."""
    ctx = make_ctx(run_dir, cfg, seed=seed)
    ctx.simulator = SnapshotToySim()
    return ctx


class TestPPOTrainer(ControllerTrainerContract):
    """PPO keeps its batch's unfinished episodes when the designs repeat, and its checkpoints hold them."""

    train_steps = 2 * 20 + 2 * 7  # one 20-step episode per design, and 7 steps of the next
    timing_metrics = ("steps_per_s", "update_frac")

    def make_context(self, run_dir: Path, seed: int) -> RunContext:
        return snapshot_ctx(run_dir, {"trainer": SMALL_PPO}, seed=seed)


class TestPPOTrainerWithoutKeptEpisodes(TestPPOTrainer):
    def make_context(self, run_dir: Path, seed: int) -> RunContext:
        return snapshot_ctx(run_dir, {"trainer": {**SMALL_PPO, "keep_episodes": False}}, seed=seed)


class TestPPOTrainerOnBatchesWithoutSnapshots(TestPPOTrainer):
    """A simulator whose batches cannot snapshot: the checkpoint holds no episodes."""

    same_designs_resume_gap = (
        "the batch cannot snapshot, so a checkpoint holds no unfinished episodes and a resumed trainer starts "
        "new ones (trainer.keep_episodes=false resumes exactly)"
    )

    def make_context(self, run_dir: Path, seed: int) -> RunContext:
        return make_ctx(run_dir, {"trainer": SMALL_PPO}, seed=seed)


class ToyPlugin:
    """Registers the toy space and simulator of ``rl_toys`` for runs through the runner."""

    @hookimpl
    def register_design_spaces(self, register: Register) -> None:
        register(toy_space, name="toy_box")

    @hookimpl
    def register_simulators(self, register: Register) -> None:
        register(ToySim, name="toy")


def toy_run(algorithm: dict[str, Any]) -> DictConfig:
    """A run config of ``algorithm`` with trainer ``ppo`` on the toy."""
    return OmegaConf.create({
        "seed": 0, "threads": 1, "progress": False, "checkpoint_every": 1, "keep_checkpoints": [], "top_k": 3,
        "budget": {"name": "smoke"}, "space": {"name": "toy_box"}, "sim": {"name": "toy"},
        "trainer": {**SMALL_PPO, "epochs": 1}, "controller": SMALL_MLP, "algorithm": algorithm,
    })


class ToyAlgorithmContract(AlgorithmContract):

    @pytest.fixture(scope="class")
    @classmethod
    def registry(cls) -> Registry:
        import coopt_rl.plugin

        return Registry(plugins=[coopt_rl.plugin, ToyPlugin()], load_entry_points=False)


# One iteration per design: ppo keeps a batch's unfinished episodes while the designs repeat, which
# the toy's checkpoints do not hold (see TestPPOTrainerOnBatchesWithoutSnapshots).
SEARCH = {"total_steps": 4 * 80, "num_designs": 4, "steps_per_iter": 80, "envs": 2, "eval_episodes": 2}


class TestCMAES(ToyAlgorithmContract):
    timing_metrics = TestPPOTrainer.timing_metrics

    def make_config(self, registry: Registry, tmp_dir: Path) -> DictConfig:
        return toy_run({"name": "cmaes", **SEARCH, "sigma0": 0.3, "popsize": 2})


class TestBayesOpt(ToyAlgorithmContract):
    timing_metrics = TestPPOTrainer.timing_metrics

    def make_config(self, registry: Registry, tmp_dir: Path) -> DictConfig:
        return toy_run({"name": "bayesopt", **SEARCH, "startup_trials": 2})
