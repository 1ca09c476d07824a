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
