"""Co-optimization and design-only baselines on a toy design space whose optimum is known."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from rl_toys import OPTIMUM, SMALL_PPO, make_ctx

from coopt_core.algorithms import CoOptimization
from coopt_core.errors import ConfigError


def test_smoke_coopt_moves_the_gmm_toward_the_optimum(tmp_path):
    cfg = {"trainer": SMALL_PPO,
           "distribution": {"name": "gmm", "lr": 0.2, "prune_every": 2000, "seed": 0}}
    ctx = make_ctx(tmp_path, cfg)
    algo = CoOptimization(total_steps=12_000, steps_per_iter=8 * 20, designs_per_iter=8,
                          warmup_steps=800, mode_steps=640, eval_episodes=4)
    algo.setup(ctx)
    gmm = algo.distribution
    start = np.linalg.norm(gmm.mode() - OPTIMUM)
    entropy0 = gmm.entropy()
    pruned = []
    while not algo.finished:
        m = algo.step(ctx)
        pruned += m.get("pruned", [])
    end = np.linalg.norm(gmm.mode() - OPTIMUM)
    assert end < 0.1 < start, (start, end, gmm.mode())
    assert gmm.entropy() < entropy0 - 1.0
    assert pruned and gmm.num_alive == 8 - len(pruned)
    res = algo.result(ctx)
    assert np.allclose(res.best_design, gmm.mode())
    # a design-cost of ||d - d*||^2 per step over 20 steps: the mode must beat the default design
    assert res.best_score > algo.trainer.evaluate(ctx.space.default(), 4, seed=0)


@pytest.mark.parametrize("name,extra", [("cmaes", {"sigma0": 0.3, "popsize": 4}), ("bayesopt", {"startup_trials": 3})])
def test_design_search_baselines_improve_on_the_default_and_resume_exactly(tmp_path, name, extra):
    cfg = {"trainer": {**SMALL_PPO, "epochs": 1}}
    alg_cfg = {"name": name, "total_steps": 10 * 160, "num_designs": 10, "steps_per_iter": 160, "envs": 4,
               "eval_episodes": 2, **extra}

    def build():
        ctx = make_ctx(tmp_path, {**cfg, "algorithm": alg_cfg})
        algo = ctx.make("algorithm")
        algo.setup(ctx)
        return ctx, algo

    ctx, algo = build()
    states = []
    while not algo.finished:
        algo.step(ctx)
        # deep copies: a state dict holds live tensors, as the runner saves it to disk at once
        states.append(copy.deepcopy((algo.state_dict(), ctx.np_rng.bit_generator.state, ctx.torch_gen.get_state())))
    res = algo.result(ctx)
    default_dist = np.linalg.norm(ctx.space.default() - OPTIMUM)
    assert len(res.extra["design_scores"]) == 10
    assert np.linalg.norm(res.best_design - OPTIMUM) < default_dist / 2
    # resume after the 4th design: the optimizer replays to the same 5th..10th proposals
    ctx2, algo2 = build()
    state, np_state, torch_state = states[3]
    algo2.load_state_dict(state)
    ctx2.np_rng.bit_generator.state = np_state
    ctx2.torch_gen.set_state(torch_state)
    while not algo2.finished:
        algo2.step(ctx2)
    assert algo2.history == algo.history


def test_bad_parameters_raise_config_errors(tmp_path):
    ctx = make_ctx(tmp_path, {"algorithm": {"name": "cmaes", "total_steps": 10, "num_designs": 0, "steps_per_iter": 5}})
    with pytest.raises(ConfigError, match="num_designs"):
        ctx.make("algorithm")
    ctx = make_ctx(tmp_path, {"trainer": {"name": "ppo", "clip": -1.0}})
    with pytest.raises(ConfigError, match="clip"):
        ctx.make("trainer")
    ctx = make_ctx(tmp_path, {"trainer": {"name": "ppo", "n_stepz": 5}})
    with pytest.raises(ConfigError, match="n_steps"):
        ctx.make("trainer")


def test_fresh_mode_controller_restarts_the_controller_once_and_still_learns_the_mode(tmp_path):
    cfg = {"trainer": SMALL_PPO,
           "distribution": {"name": "gmm", "lr": 0.2, "prune_every": 2000, "seed": 0}}
    ctx = make_ctx(tmp_path, cfg)
    algo = CoOptimization(total_steps=8_000, steps_per_iter=8 * 20, designs_per_iter=8,
                          warmup_steps=800, mode_steps=3_200, fresh_mode_controller=True, eval_episodes=4)
    algo.setup(ctx)
    controllers = []
    while not algo.finished:
        phase = algo.phase()
        algo.step(ctx)
        controllers.append((phase, algo.trainer.controller))
    mode_starts = [i for i, (phase, _) in enumerate(controllers) if phase == "mode"]
    first = mode_starts[0]
    # a new controller object exactly at the first mode iteration, and never again
    assert controllers[first][1] is not controllers[first - 1][1]
    assert all(controllers[i][1] is controllers[first][1] for i in mode_starts)
    assert algo.state_dict()["controller_reset"] is True
    res = algo.result(ctx)
    assert res.best_score > algo.trainer.evaluate(ctx.space.default(), 4, seed=0)
