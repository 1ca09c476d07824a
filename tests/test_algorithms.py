"""The generic algorithms resume exactly, in-process, on the example plugin."""

import json

import pytest

from coopt_core import registry as registry_module
from coopt_core.config import compose_run_config
from coopt_core.runner import Run


@pytest.mark.parametrize("algorithm", ["random_search", "fixed_design"])
def test_resume_reproduces_uninterrupted_run(example_registry, monkeypatch, tmp_path, algorithm):
    monkeypatch.setattr(registry_module, "_REGISTRY", example_registry)
    cfg = compose_run_config(["+space=pendulum_arm", f"+algorithm={algorithm}", "budget=smoke", "progress=false",
                              "threads=1", "algorithm.total_steps=16000", "algorithm.steps_per_iter=3000"],
                             example_registry)
    full = Run(cfg, tmp_path / "full", example_registry).execute()
    part = Run(cfg, tmp_path / "part", example_registry)
    assert part.execute(max_iterations=2) is None
    resumed = Run(cfg, tmp_path / "part", example_registry).execute(resume=True)
    assert resumed is not None and full is not None
    assert resumed.best_score == full.best_score

    def records(run):
        lines = (tmp_path / run / "metrics.jsonl").read_text().splitlines()
        return [{k: v for k, v in json.loads(x).items() if k != "wall_time"} for x in lines]

    assert records("part") == records("full") and len(records("full")) > 2


def test_kept_checkpoints_restore_the_run_at_those_fractions(example_registry, monkeypatch, tmp_path):
    monkeypatch.setattr(registry_module, "_REGISTRY", example_registry)
    cfg = compose_run_config(["+space=pendulum_arm", "+algorithm=random_search", "budget=smoke", "progress=false",
                              "threads=1", "algorithm.total_steps=16000", "algorithm.steps_per_iter=3000",
                              "checkpoint_every=100", "keep_checkpoints=[0.5,1.0]"], example_registry)
    run = Run(cfg, tmp_path / "run", example_registry)
    run.execute()
    kept = run.kept_checkpoints()
    assert sorted(kept) == [0.5, 1.0] and kept[0.5].name == "at_0.5.pt"
    _, half = run.load_finished(kept[0.5])
    _, end = run.load_finished(kept[1.0])
    done_half, total = half.progress()
    assert total == 16000 and 8000 <= done_half < 16000  # the first iteration at or past half the budget
    assert end.progress()[0] >= 16000 and end.finished and not half.finished
    records = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert done_half == min(r["progress"] for r in records if r["progress"] >= 8000)


@pytest.mark.parametrize("value", ["[0.5,2]", "[0]", "half"])
def test_invalid_keep_checkpoints_is_a_config_error(example_registry, tmp_path, value):
    from coopt_core.errors import ConfigError

    cfg = compose_run_config(["+space=pendulum_arm", "budget=smoke", "progress=false", f"keep_checkpoints={value}"],
                             example_registry)
    with pytest.raises(ConfigError, match="keep_checkpoints=.*fractions of the budget in \\(0, 1\\]"):
        Run(cfg, tmp_path / "run", example_registry).execute()


def test_design_search_keeps_its_best_designs_own_controller(example_registry, monkeypatch, tmp_path):
    from coopt_core.errors import ConfigError

    monkeypatch.setattr(registry_module, "_REGISTRY", example_registry)
    cfg = compose_run_config(["+space=pendulum_arm", "+algorithm=random_search", "budget=smoke", "progress=false",
                              "threads=1", "algorithm.total_steps=16000", "algorithm.num_designs=4",
                              "algorithm.steps_per_iter=4000"], example_registry)
    run = Run(cfg, tmp_path / "run", example_registry)
    result = run.execute()
    ctx, algo = run.load_finished()
    scores = [s for _, s in algo.history]
    assert scores.index(max(scores)) < len(scores) - 1  # so the last controller is not the best one's
    last_controller = algo.trainer.evaluate(result.best_design, algo.eval_episodes, seed=ctx.seed)
    again = algo.evaluate(ctx)  # the run's seed: repeats the evaluation that scored the best design
    assert again["best_score"] == result.best_score != last_controller
    assert again["best_design"] == ctx.space.to_json(result.best_design)
    fresh = algo.evaluate(ctx, episodes=2, seed=1234)
    assert (fresh["episodes"], fresh["seed"]) == (2, 1234) and fresh["best_score"] != again["best_score"]
    with pytest.raises(ConfigError, match="episodes must be >= 1; got 0"):
        algo.evaluate(ctx, episodes=0)


def test_an_algorithm_without_episodes_refuses_an_evaluation_seed():
    from coopt_core.algorithm import Algorithm, RunResult
    from coopt_core.errors import ConfigError

    class OneShot(Algorithm):
        name = "one_shot"

        def setup(self, ctx): ...
        def step(self, ctx): return {}
        def progress(self): return 1, 1
        def state_dict(self): return {}
        def load_state_dict(self, state): ...
        def result(self, ctx): return RunResult(best_design=None, best_score=1.5, score_name="-rmse")

    assert OneShot().evaluate(None) == {"best_score": 1.5, "score_name": "-rmse"}
    with pytest.raises(ConfigError, match="'one_shot' does not evaluate in episodes"):
        OneShot().evaluate(None, seed=3)


def test_cpu_time_is_recorded_and_carried_over_a_resume(example_registry, monkeypatch, tmp_path):
    monkeypatch.setattr(registry_module, "_REGISTRY", example_registry)
    cfg = compose_run_config(["+space=pendulum_arm", "+algorithm=random_search", "budget=smoke", "progress=false",
                              "threads=1", "algorithm.total_steps=16000", "algorithm.steps_per_iter=3000"],
                             example_registry)
    assert Run(cfg, tmp_path / "part", example_registry).execute(max_iterations=2) is None
    first = json.loads((tmp_path / "part" / "checkpoints" / "state.json").read_text())["cpu_time"]
    assert first > 0
    assert Run(cfg, tmp_path / "part", example_registry).execute(resume=True) is not None
    summary = json.loads((tmp_path / "part" / "summary.json").read_text())
    assert summary["cpu_time_s"] > first  # the resumed part adds to what the checkpoint held
