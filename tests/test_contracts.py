"""The trainer and algorithm contracts on the core's algorithms and the example plugin's ``cem`` trainer."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from coopt_core.config import compose_run_config
from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.runner import build_context
from coopt_core.testing import AlgorithmContract, ControllerTrainerContract

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "coopt-pendulum-example"
# 20-step episodes and 5 CEM candidates: one generation over two designs is 200 env steps
TINY = ["+space=pendulum_arm", "budget=smoke", "task.horizon=20", "trainer.population=4"]


@pytest.fixture(scope="module")
def pendulum_registry() -> Iterator[Registry]:
    """The example plugin, registered directly."""
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(EXAMPLE))
        import coopt_pendulum_example.plugin as plugin

        yield Registry(plugins=[plugin], load_entry_points=False)


class TestCEMTrainer(ControllerTrainerContract):
    train_steps = 200

    @pytest.fixture(autouse=True)
    def _registry(self, pendulum_registry: Registry) -> None:
        self.registry = pendulum_registry

    def make_context(self, run_dir: Path, seed: int) -> RunContext:
        cfg = compose_run_config([*TINY, "threads=1", f"seed={seed}"], self.registry)
        return build_context(cfg, run_dir, self.registry)


class ExampleAlgorithmContract(AlgorithmContract):
    @pytest.fixture(scope="class")
    @classmethod
    def registry(cls, pendulum_registry: Registry) -> Registry:
        return pendulum_registry


class TestCoOptimization(ExampleAlgorithmContract):
    interrupt_after = 3  # resumed into the mode phase, whose fresh controller starts after loading

    def overrides(self, tmp_dir: Path) -> list[str]:
        return [*TINY, "+algorithm=coopt", "algorithm.total_steps=800", "algorithm.steps_per_iter=200",
                "algorithm.designs_per_iter=2", "algorithm.warmup_steps=200", "algorithm.mode_steps=200",
                "algorithm.fresh_mode_controller=true", "algorithm.eval_episodes=2"]


class TestFixedDesign(ExampleAlgorithmContract):
    def overrides(self, tmp_dir: Path) -> list[str]:
        return [*TINY, "+algorithm=fixed_design", "algorithm.total_steps=800", "algorithm.steps_per_iter=200",
                "algorithm.envs=2", "algorithm.eval_episodes=2"]


class TestRandomSearch(ExampleAlgorithmContract):
    interrupt_after = 3  # inside the second design's training

    def overrides(self, tmp_dir: Path) -> list[str]:
        return [*TINY, "+algorithm=random_search", "algorithm.total_steps=1200", "algorithm.num_designs=3",
                "algorithm.steps_per_iter=200", "algorithm.envs=2", "algorithm.eval_episodes=2"]
