from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from coopt_core.checkpoint import load_tensors
from coopt_core.config import compose_run_config
from coopt_core.errors import ConfigError
from coopt_core.registry import Registry
from coopt_core.runner import Run
from coopt_core.testing import PluginContract


class TestPlugin(PluginContract):
    plugin_name = "beacons"


@pytest.fixture(scope="module")
def registry() -> Registry:
    return Registry()


def _tiny(map_path: Path, *extra: str, trained: bool = True) -> list[str]:
    base = [
        "+space=beacon_grid", "budget=smoke", "threads=1", "progress=false",
        f"space.map={map_path}", "space.channels=2", "space.grid=[5,4]", "task.test_spacing=100",
    ]
    if trained:
        base += ["controller.blocks=1", "controller.width=32", "algorithm.batch_size=64", "algorithm.chunk=20"]
    return base + list(extra)


def test_defaults_compose_to_the_paper_pipeline(registry: Registry) -> None:
    cfg = compose_run_config(["+space=beacon_grid", "budget=paper"], registry)
    assert (cfg.sim.name, cfg.task.name, cfg.algorithm.name, cfg.distribution.name, cfg.controller.name) == (
        "rf_propagation", "localization", "end_to_end", "softmax_relaxation", "inference_net")
    assert (cfg.controller.blocks, cfg.controller.width, cfg.algorithm.batch_size) == (6, 1024, 1000)
    assert (cfg.algorithm.iterations, cfg.task.test_spacing, cfg.task.samples_per_location) == (1_100_000, 4.0, 100)


def test_smoke_run_writes_summary_and_heatmap(registry: Registry, tmp_path: Path, room_map: Path) -> None:
    cfg = compose_run_config(_tiny(room_map, "algorithm.iterations=40", "algorithm.knn=true",
                                   "algorithm.knn_database=500"), registry)
    result = Run(cfg, tmp_path / "run", registry).execute()
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    for key in ("rmse", "worst_rmse", "fail_0.1", "fail_0.2", "beacons"):
        assert key in summary["network"] and key in summary["knn"]
    assert summary["knn"]["k"] in (1, 5, 10, 20) and summary["protocol"]["test_spacing"] == 100
    assert result.best_score == pytest.approx(-summary["network"]["rmse"])
    assert (tmp_path / "run" / "plots" / "error_map_network.png").stat().st_size > 10_000
    assert (tmp_path / "run" / "designs" / "inference_net.pt").is_file()
    records = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert {"loss", "alpha", "lambda", "expected_beacons"} <= set(records[0])


def test_resume_ends_where_an_uninterrupted_run_ends(registry: Registry, tmp_path: Path, room_map: Path) -> None:
    over = _tiny(room_map, "algorithm.iterations=60")
    full = Run(compose_run_config(over, registry), tmp_path / "full", registry)
    full.execute()
    part = Run(compose_run_config(over, registry), tmp_path / "part", registry)
    assert part.execute(max_iterations=2) is None
    Run(compose_run_config(over, registry), tmp_path / "part", registry).execute(resume=True)
    a = load_tensors(tmp_path / "full" / "checkpoints" / "state.pt")["algorithm"]
    b = load_tensors(tmp_path / "part" / "checkpoints" / "state.pt")["algorithm"]
    assert a["done"] == b["done"] == 60
    torch.testing.assert_close(a["dist"]["w"], b["dist"]["w"], rtol=0, atol=0)
    for key in a["net"]:
        torch.testing.assert_close(a["net"][key], b["net"][key], rtol=0, atol=0)
    assert a["optimizer"]["state"].keys() == b["optimizer"]["state"].keys()


def test_more_lambda_gives_fewer_beacons(registry: Registry, tmp_path: Path, room_map: Path) -> None:
    counts = {}
    for lam in (0.0, 2.0):
        over = _tiny(room_map, "algorithm.iterations=120", "distribution.lam_schedule=fixed",
                     f"distribution.lam={lam}", "distribution.init_std=0.1")
        result = Run(compose_run_config(over, registry), tmp_path / f"lam{lam}", registry).execute()
        counts[lam] = int(np.count_nonzero(result.best_design))
    assert counts[2.0] < counts[0.0]
    assert counts[2.0] <= 2 and counts[0.0] >= 5  # of 20 locations


def test_fixed_allocation_and_knn_baselines(registry: Registry, tmp_path: Path, room_map: Path) -> None:
    fixed = Run(compose_run_config(_tiny(room_map, "+algorithm=fixed_allocation", "algorithm.allocation=sparse",
                                         "algorithm.iterations=40"), registry), tmp_path / "fixed", registry).execute()
    assert np.count_nonzero(fixed.best_design) == round(20 * 180 / 625)
    knn = Run(compose_run_config(_tiny(room_map, "+algorithm=knn", "algorithm.allocation=dense",
                                       "algorithm.database=400", trained=False), registry),
              tmp_path / "knn", registry).execute()
    assert knn.extra["knn"]["k"] in (1, 5, 10, 20) and knn.extra["beacons"] == round(20 * 544 / 625)
    # a learned allocation can be handed to the baselines through its best.json
    best = tmp_path / "fixed" / "designs" / "best.json"
    again = Run(compose_run_config(_tiny(room_map, "+algorithm=knn", f"algorithm.allocation={best}",
                                         "algorithm.database=400", trained=False), registry),
                tmp_path / "knn2", registry).execute()
    np.testing.assert_array_equal(again.best_design, fixed.best_design)
    with pytest.raises(ConfigError, match="Did you mean 'dense'"):
        Run(compose_run_config(_tiny(room_map, "+algorithm=knn", "algorithm.allocation=dens", trained=False), registry),
            tmp_path / "bad", registry).execute()
