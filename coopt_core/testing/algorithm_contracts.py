"""The contract of an :class:`~coopt_core.algorithm.Algorithm` (a pytest test class to subclass)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from omegaconf import DictConfig, open_dict

from coopt_core.checkpoint import load_tensors
from coopt_core.registry import Registry
from coopt_core.runner import CHECKPOINT, Run
from coopt_core.testing.checks import assert_same_state, run_records, run_summary


def resume_matches_uninterrupted(cfg: DictConfig, registry: Registry, full_dir: Path, part_dir: Path,
                                 interrupt_after: int, ignore: tuple[str, ...] = ()) -> None:
    """Assert that a run stopped after ``interrupt_after`` iterations and resumed ends as an uninterrupted one.

    The uninterrupted run is the finished run in ``full_dir``; the other runs in ``part_dir`` in two
    :class:`~coopt_core.runner.Run` objects (as ``coopt resume`` does in a new process). Compared
    exactly: the records of ``metrics.jsonl``, ``summary.json`` and the last checkpoint (the
    algorithm's state and every generator's), timing keys left out.

    Args:
        cfg: The run config.
        registry: The plugin registry.
        full_dir: The directory of the finished uninterrupted run of ``cfg``.
        part_dir: A directory for the interrupted run.
        interrupt_after: Iterations before the interruption (fewer than the run has).
        ignore: Further metrics and summary keys that measure time.

    Raises:
        AssertionError: Where the two runs differ, or when the run has no more than ``interrupt_after``
            iterations.
    """
    iterations = len(run_records(full_dir))
    assert iterations > interrupt_after, (
        f"the run has {iterations} iterations, so it cannot be interrupted after {interrupt_after}: "
        "raise its budget or lower interrupt_after"
    )
    assert Run(cfg, part_dir, registry).execute(max_iterations=interrupt_after) is None
    assert len(run_records(part_dir)) == interrupt_after
    assert Run(cfg, part_dir, registry).execute(resume=True) is not None
    assert_same_state(run_records(part_dir, ignore), run_records(full_dir, ignore), "metrics.jsonl of the resumed run")
    assert_same_state(run_summary(part_dir, ignore), run_summary(full_dir, ignore), "summary.json of the resumed run")
    assert_same_state(_checkpoint(part_dir), _checkpoint(full_dir), "last checkpoint of the resumed run")


def _checkpoint(run_dir: Path) -> dict[str, Any]:
    state = load_tensors(run_dir / CHECKPOINT)
    return {"iteration": state["iteration"], "algorithm": state["algorithm"], "rng": state["rng"]}


class AlgorithmContract:
    """Checks an :class:`~coopt_core.algorithm.Algorithm` through the runner, on a tiny run.

    Subclass it and implement :meth:`overrides` (``coopt run`` overrides of a run that takes seconds)
    or :meth:`make_config`; pytest then runs every check on that run:

    * ``state_dict`` -> checkpoint -> ``load_state_dict`` into a freshly built algorithm restores the
      same state and progress;
    * two runs at one seed write the same metrics, summary and final checkpoint;
    * a run interrupted after :attr:`interrupt_after` iterations and resumed ends exactly as an
      uninterrupted one (:func:`resume_matches_uninterrupted`).

    The plugin registry is the fixture ``registry`` (class-scoped; default: the installed plugins);
    a test module overrides it with a class-scoped fixture of its own to test a plugin it registers
    directly.

    Example::

        class TestMyAlgorithm(AlgorithmContract):
            def overrides(self, tmp_dir):
                return ["+space=my_space", "+algorithm=mine", "budget=smoke", "algorithm.iterations=4"]

    Attributes:
        interrupt_after: Iterations before the interruption of the resume check (the run must have
            more); None for an algorithm that finishes in one iteration, where only the state round trip
            and the seeding are checked.
        timing_metrics: Metrics and summary keys that measure time (not compared), besides
            ``wall_time``, ``wall_time_s``, ``cpu_time_s`` and ``versions``.
    """

    interrupt_after: int | None = 2
    timing_metrics: tuple[str, ...] = ()

    # -- hooks --------------------------------------------------------------------------------
    def overrides(self, tmp_dir: Path) -> list[str]:
        """``coopt run`` overrides of the tiny run (``progress=false`` and ``threads=1`` are added)."""
        raise NotImplementedError

    def make_config(self, registry: Registry, tmp_dir: Path) -> DictConfig:
        """The run config (default: :meth:`overrides` composed as ``coopt run`` composes them).

        Args:
            registry: The plugin registry.
            tmp_dir: A directory for files the run reads (e.g. a map).
        """
        from coopt_core.config import compose_run_config

        return compose_run_config(["progress=false", "threads=1", *self.overrides(tmp_dir)], registry)

    # -- fixtures -----------------------------------------------------------------------------
    @pytest.fixture(scope="class")
    @classmethod
    def registry(cls) -> Registry:
        """The plugin registry of the runs."""
        return Registry()

    @pytest.fixture(scope="class")
    @classmethod
    def run_config(cls, registry: Registry, tmp_path_factory: pytest.TempPathFactory) -> DictConfig:
        """The config of the tiny run."""
        cfg = cls().make_config(registry, tmp_path_factory.mktemp("inputs"))
        with open_dict(cfg):
            cfg.progress = False
            if cfg.get("threads") is None:
                cfg.threads = 1
        return cfg

    @pytest.fixture(scope="class")
    @classmethod
    def finished_run(cls, registry: Registry, run_config: DictConfig,
                     tmp_path_factory: pytest.TempPathFactory) -> Path:
        """The directory of one uninterrupted run of :func:`run_config`."""
        run_dir = tmp_path_factory.mktemp("uninterrupted")
        assert Run(run_config, run_dir, registry).execute() is not None
        return run_dir

    # -- checks -------------------------------------------------------------------------------
    def test_state_round_trip(self, registry: Registry, run_config: DictConfig, tmp_path: Path) -> None:
        steps = max(1, self.interrupt_after or 1)
        run = Run(run_config, tmp_path / "run", registry)
        run.execute(max_iterations=steps)
        saved = load_tensors(tmp_path / "run" / CHECKPOINT)
        progress = json.loads((tmp_path / "run" / "checkpoints" / "state.json").read_text())
        _, algo = Run(run_config, tmp_path / "run", registry).load_finished()
        assert_same_state(algo.state_dict(), saved["algorithm"], "state_dict() after load_state_dict")
        assert list(algo.progress()) == [progress["progress"], progress["total"]], "progress() after load_state_dict"

    def test_same_seed_same_run(self, registry: Registry, run_config: DictConfig, finished_run: Path,
                                tmp_path: Path) -> None:
        assert Run(run_config, tmp_path / "again", registry).execute() is not None
        ignore = self.timing_metrics
        assert_same_state(run_records(tmp_path / "again", ignore), run_records(finished_run, ignore), "metrics.jsonl")
        assert_same_state(run_summary(tmp_path / "again", ignore), run_summary(finished_run, ignore), "summary.json")
        assert_same_state(_checkpoint(tmp_path / "again"), _checkpoint(finished_run), "last checkpoint")

    def test_resume_equals_uninterrupted_run(self, registry: Registry, run_config: DictConfig, finished_run: Path,
                                             tmp_path: Path) -> None:
        if self.interrupt_after is None:
            pytest.skip("the algorithm finishes in one iteration: there is no run to interrupt")
        resume_matches_uninterrupted(run_config, registry, finished_run, tmp_path / "part", self.interrupt_after,
                                     self.timing_metrics)
