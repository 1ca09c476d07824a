"""The contract of a :class:`~coopt_core.trainer.ControllerTrainer` (a pytest test class to subclass)."""

from __future__ import annotations

import copy
import random
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest
import torch

from coopt_core.checkpoint import load_tensors, restore_rng_state, rng_state, save_tensors
from coopt_core.testing.checks import EpisodeCounter, assert_same_state, same_state

if TYPE_CHECKING:
    from coopt_core.design_space import Design
    from coopt_core.run_context import RunContext
    from coopt_core.trainer import ControllerTrainer, TrainResult


def seed_globals(seed: int) -> None:
    """Seed torch's, numpy's and Python's global generators, as the runner does for every run."""
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


class ControllerTrainerContract:
    """Checks a :class:`~coopt_core.trainer.ControllerTrainer`: state, episodes, seeding, resets, resume.

    Subclass it and implement :meth:`make_context`, a small and fast run context whose config names
    the trainer (``cfg.trainer``); pytest then runs every check on that trainer:

    * ``state_dict`` -> ``load_state_dict`` into a fresh trainer gives the same evaluation and the same
      next :meth:`~coopt_core.trainer.ControllerTrainer.train` (and likewise ``controller_state``);
    * ``evaluate(design, episodes=k)`` runs ``k`` episodes (counted on the simulator's envs and batches);
    * two trainers at one seed train and evaluate identically, whatever the global generators hold
      (all randomness comes from ``ctx.np_rng`` and ``ctx.torch_gen``);
    * ``reset_controller`` gives new weights, and training goes on;
    * training, checkpointing (as the runner does: :func:`~coopt_core.checkpoint.save_tensors` with the
      generators' state), loading into a fresh trainer and training on ends where training
      without the interruption ends -- on new designs, and on the same designs again (as a
      fixed-design run trains them).

    Example::

        class TestMyTrainer(ControllerTrainerContract):
            def make_context(self, run_dir, seed):
                return RunContext(cfg=OmegaConf.create({"trainer": {"name": "mine"}}), ...)

    Attributes:
        train_steps: Env steps of each ``train`` call: enough for every design to finish an episode.
        num_designs: Designs of each ``train`` call.
        eval_episodes: The ``episodes`` of the episode-count check (besides 1).
        timing_metrics: Metrics of :class:`~coopt_core.trainer.TrainResult` that measure time (they
            differ between identical runs and are not compared).
        same_designs_resume_gap: Why the trainer is known not to resume exactly when it trains the
            designs of its last ``train`` call again (e.g. it continues their unfinished episodes,
            which a checkpoint cannot hold); that check then must fail (a strict xfail). None: no gap.
    """

    train_steps: int = 40
    num_designs: int = 2
    eval_episodes: int = 3
    timing_metrics: tuple[str, ...] = ()
    same_designs_resume_gap: str | None = None

    # -- hooks --------------------------------------------------------------------------------
    def make_context(self, run_dir: Path, seed: int) -> RunContext:
        """A fresh run context whose config names the trainer under test.

        Args:
            run_dir: The context's run directory.
            seed: The run's seed (of ``ctx.np_rng`` and ``ctx.torch_gen``).
        """
        raise NotImplementedError

    def make_trainer(self, ctx: RunContext) -> ControllerTrainer:
        """The trainer under test, not set up (default: the one ``ctx.cfg.trainer`` names)."""
        trainer: ControllerTrainer = ctx.make("trainer")
        return trainer

    def train_designs(self, ctx: RunContext, call: int) -> list[Design]:
        """The designs of the ``call``-th ``train`` call (default: :attr:`num_designs` samples, new for each call)."""
        return list(ctx.space.sample(self.num_designs, np.random.default_rng(1000 + call)))

    def eval_design(self, ctx: RunContext) -> Design:
        """The design evaluated by the checks (default: the space's default)."""
        return ctx.space.default()

    # -- helpers ------------------------------------------------------------------------------
    def _fresh(self, run_dir: Path, seed: int) -> tuple[RunContext, ControllerTrainer]:
        ctx = self.make_context(run_dir, seed)
        trainer = self.make_trainer(ctx)
        trainer.setup(ctx)
        return ctx, trainer

    def _outcome(self, result: TrainResult) -> dict[str, Any]:
        """What two identical ``train`` calls must agree on."""
        return {
            "design_returns": np.asarray(result.design_returns, dtype=np.float64),
            "env_steps": int(result.env_steps),
            "episodes": [(e.index, e.ret, e.length, e.unstable) for e in result.episodes],
            "metrics": {k: v for k, v in result.metrics.items() if k not in self.timing_metrics},
        }

    def _evaluation(self, ctx: RunContext, trainer: ControllerTrainer) -> float:
        return trainer.evaluate(self.eval_design(ctx), episodes=2, seed=0)

    # -- checks -------------------------------------------------------------------------------
    def test_state_round_trip(self, tmp_path: Path) -> None:
        ctx, trainer = self._fresh(tmp_path, seed=0)
        trainer.train(self.train_designs(ctx, 0), self.train_steps)
        save_tensors(tmp_path / "state.pt", {"trainer": trainer.state_dict(),
                                             "rng": rng_state(ctx.np_rng, ctx.torch_gen)})
        expected = (self._evaluation(ctx, trainer), self._outcome(trainer.train(self.train_designs(ctx, 1),
                                                                                self.train_steps)))
        after = copy.deepcopy(trainer.state_dict())

        ctx2, other = self._fresh(tmp_path, seed=1)
        saved = load_tensors(tmp_path / "state.pt")
        other.load_state_dict(saved["trainer"])
        restore_rng_state(saved["rng"], ctx2.np_rng, ctx2.torch_gen)
        assert_same_state(other.state_dict(), saved["trainer"], "state_dict() after load_state_dict")
        got = (self._evaluation(ctx2, other), self._outcome(other.train(self.train_designs(ctx2, 1),
                                                                        self.train_steps)))
        assert_same_state(got[0], expected[0], "evaluate() after load_state_dict")
        assert_same_state(got[1], expected[1], "the next train() after load_state_dict")
        assert_same_state(other.state_dict(), after, "state_dict() after the next train()")

    def test_controller_state_round_trip(self, tmp_path: Path) -> None:
        ctx, trainer = self._fresh(tmp_path, seed=0)
        trainer.train(self.train_designs(ctx, 0), self.train_steps)
        save_tensors(tmp_path / "controller.pt", trainer.controller_state())
        ctx2, other = self._fresh(tmp_path, seed=1)
        other.load_controller_state(load_tensors(tmp_path / "controller.pt"))
        assert_same_state(self._evaluation(ctx2, other), self._evaluation(ctx, trainer),
                          "evaluate() after load_controller_state")

    def test_evaluate_runs_the_requested_episodes(self, tmp_path: Path) -> None:
        ctx, trainer = self._fresh(tmp_path, seed=0)
        design = self.eval_design(ctx)
        for episodes in (1, self.eval_episodes):
            with EpisodeCounter(ctx.simulator) as counter:
                score = trainer.evaluate(design, episodes=episodes, seed=0)
            assert isinstance(score, float)
            assert counter.episodes == episodes, (
                f"evaluate(design, episodes={episodes}) ran {counter.episodes} episodes on the simulator's envs "
                "and batches"
            )

    def test_same_seed_same_results(self, tmp_path: Path) -> None:
        runs = []
        for perturb in (1, 2):  # a trainer must not draw from the global generators
            ctx = self.make_context(tmp_path, 3)
            seed_globals(perturb)
            trainer = self.make_trainer(ctx)
            trainer.setup(ctx)
            outcomes = []
            for call in range(2):
                seed_globals(perturb + 10 * call)
                outcomes.append(self._outcome(trainer.train(self.train_designs(ctx, call), self.train_steps)))
            score = self._evaluation(ctx, trainer)
            assert_same_state(self._evaluation(ctx, trainer), score, "evaluate() called again")
            runs.append((outcomes, score, copy.deepcopy(trainer.state_dict())))
        assert_same_state(runs[1][0], runs[0][0], "train() at one seed")
        assert_same_state(runs[1][1], runs[0][1], "evaluate() at one seed")
        assert_same_state(runs[1][2], runs[0][2], "state_dict() at one seed")

    def test_reset_controller_gives_new_weights(self, tmp_path: Path) -> None:
        ctx, trainer = self._fresh(tmp_path, seed=0)
        trainer.train(self.train_designs(ctx, 0), self.train_steps)
        trained = copy.deepcopy(trainer.controller.state_dict())
        trainer.reset_controller()
        assert not same_state(trainer.controller.state_dict(), trained), (
            "reset_controller() kept the trained controller's weights")
        designs = self.train_designs(ctx, 1)
        result = trainer.train(designs, self.train_steps)
        assert result.env_steps >= 1 and len(result.design_returns) == len(designs)
        assert isinstance(self._evaluation(ctx, trainer), float)

    @pytest.mark.parametrize("same_designs", [False, True], ids=["new_designs", "same_designs"])
    def test_resume_equals_uninterrupted_training(self, tmp_path: Path, same_designs: bool) -> None:
        if same_designs and self.same_designs_resume_gap:
            if self._resumes(tmp_path, same_designs):
                pytest.fail("the trainer resumes exactly on the same designs now: set same_designs_resume_gap = None")
            pytest.xfail(self.same_designs_resume_gap)
        assert self._resumes(tmp_path, same_designs, check=True)

    def _resumes(self, tmp_path: Path, same_designs: bool, check: bool = False) -> bool:
        """Whether training on after a checkpoint equals training without one (``check``: raise where not)."""
        second = 0 if same_designs else 1

        def run(interrupt: bool) -> tuple[Any, float, dict[str, Any]]:
            seed_globals(5)  # as the runner seeds them when it builds a run's context
            ctx, trainer = self._fresh(tmp_path, seed=5)
            trainer.train(self.train_designs(ctx, 0), self.train_steps)
            if interrupt:  # checkpoint, then a fresh process: build, set up, load, restore the generators
                save_tensors(tmp_path / "checkpoint.pt", {"trainer": trainer.state_dict(),
                                                          "rng": rng_state(ctx.np_rng, ctx.torch_gen)})
                seed_globals(5)
                ctx, trainer = self._fresh(tmp_path, seed=5)
                saved = load_tensors(tmp_path / "checkpoint.pt")
                trainer.load_state_dict(saved["trainer"])
                restore_rng_state(saved["rng"], ctx.np_rng, ctx.torch_gen)
            outcome = self._outcome(trainer.train(self.train_designs(ctx, second), self.train_steps))
            return outcome, self._evaluation(ctx, trainer), copy.deepcopy(trainer.state_dict())

        full, resumed = run(False), run(True)
        if not check:
            return same_state(resumed, full)
        assert_same_state(resumed[0], full[0], "train() after resuming")
        assert_same_state(resumed[1], full[1], "evaluate() after resuming")
        assert_same_state(resumed[2], full[2], "state_dict() after resuming")
        return True
