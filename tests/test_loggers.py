"""Run loggers: TensorBoard and MLflow hold what metrics.jsonl holds, a plugin's logger receives the
records, a resumed run shows no step twice, and a bad ``loggers`` value is refused before anything is written."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from coopt_core import hookimpl
from coopt_core.config import compose_run_config
from coopt_core.errors import CooptError
from coopt_core.loggers import RunLogger, split_record
from coopt_core.metrics import read_metrics
from coopt_core.registry import Registry
from coopt_core.runner import Run

SMOKE = ["+space=pendulum_arm", "budget=smoke", "progress=false", "threads=1"]
LONGER = "algorithm.total_steps=32000"  # five iterations of the smoke budget's 7,200 env steps


class Recording(RunLogger):
    """A third-party logger: keeps what it receives."""

    calls: list[tuple[str, Any]] = []

    def __init__(self, label: str = "") -> None:
        self.label = label

    def _start(self, run_dir: Path, config: dict[str, Any], resume_step: int | None) -> None:
        self.calls.append(("start", (config["seed"], resume_step, self.label)))

    def _log_record(self, record: dict[str, Any], step: int) -> None:
        self.calls.append(("record", (record, step)))

    def _log_summary(self, summary: dict[str, Any], step: int) -> None:
        self.calls.append(("summary", (summary, step)))

    def _close(self, finished: bool) -> None:
        self.calls.append(("close", finished))


class Failing(RunLogger):
    """A logger whose tracker is unreachable."""

    def _log_scalars(self, scalars: dict[str, float], step: int) -> None:
        raise ConnectionError("tracker unreachable")


class RecordingPlugin:
    __name__ = "recording_plugin"

    @hookimpl
    def register_loggers(self, register):
        register(Recording, name="recording", description="Keeps what it receives (tests).")
        register(Failing, name="failing", description="Fails to log (tests).")


@pytest.fixture
def reg(monkeypatch: pytest.MonkeyPatch) -> Registry:
    example = Path(__file__).resolve().parents[1] / "examples" / "coopt-pendulum-example"
    monkeypatch.syspath_prepend(str(example))
    import coopt_pendulum_example.plugin as plugin

    Recording.calls = []
    return Registry(plugins=[plugin, RecordingPlugin()], load_entry_points=False)


def run(reg: Registry, run_dir: Path, *overrides: str, resume: bool = False, max_iterations: int | None = None):
    cfg = compose_run_config([*SMOKE, *overrides], reg)
    return Run(cfg, run_dir, reg).execute(resume=resume, max_iterations=max_iterations)


def events(run_dir: Path) -> EventAccumulator:
    acc = EventAccumulator(str(run_dir / "tb"), size_guidance={"scalars": 0, "histograms": 0, "tensors": 0})
    acc.Reload()
    return acc


def mlflow_client(store: Path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=store.as_uri())


def numeric_keys(records: list[dict[str, Any]]) -> set[str]:
    return {k for rec in records for k in split_record(rec)[0]}


def test_trackers_hold_every_metric_of_metrics_jsonl(reg, tmp_path):
    store = tmp_path / "mlruns"
    run_dir = tmp_path / "run"
    mlflow = f"{{name:mlflow,tracking_uri:'{store.as_uri()}',experiment:tests}}"
    run(reg, run_dir, f"loggers=[tensorboard,{mlflow},recording]")
    records = list(read_metrics(run_dir / "metrics.jsonl"))
    steps = [rec["progress"] for rec in records]
    keys = numeric_keys(records)
    assert {"return_mean", "entropy", "env_steps", "iteration", "wall_time"} <= keys

    acc = events(run_dir)
    tags = acc.Tags()
    assert keys <= set(tags["scalars"]), keys - set(tags["scalars"])
    for key in keys:
        logged = {e.step: e.value for e in acc.Scalars(key)}
        expected = {rec["progress"]: rec[key] for rec in records if key in rec}
        assert sorted(logged) == sorted(expected), key
        assert all(math.isclose(logged[s], expected[s], rel_tol=1e-6) for s in expected), key
    assert "sampled_returns" in tags["histograms"]
    histogram = acc.Histograms("sampled_returns")
    assert [h.step for h in histogram] == steps
    assert histogram[0].histogram_value.num == len(records[0]["sampled_returns"])
    assert math.isclose(histogram[0].histogram_value.max, max(records[0]["sampled_returns"]), rel_tol=1e-6)
    assert {"config/text_summary", "summary/text_summary"} <= set(tags["tensors"])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert math.isclose(acc.Scalars("summary/best_score")[-1].value, summary["best_score"], rel_tol=1e-6)

    client = mlflow_client(store)
    ids = json.loads((run_dir / "mlflow_run.json").read_text())
    mlrun = client.get_run(ids["run_id"])
    assert mlrun.info.status == "FINISHED" and client.get_experiment(ids["experiment_id"]).name == "tests"
    assert keys <= set(mlrun.data.metrics)
    for key in keys:
        history = client.get_metric_history(ids["run_id"], key)
        assert [m.step for m in history] == [r["progress"] for r in records if key in r], key
    assert mlrun.data.params["seed"] == "0" and mlrun.data.params["space.name"] == "pendulum_arm"
    assert math.isclose(mlrun.data.metrics["summary/best_score"], summary["best_score"], rel_tol=1e-6)

    kinds = [c[0] for c in Recording.calls]
    assert kinds == ["start", *["record"] * len(records), "summary", "close"]
    assert Recording.calls[0][1] == (0, None, "")
    assert [c[1] for c in Recording.calls[1:-2]] == [(rec, rec["progress"]) for rec in records]
    assert Recording.calls[-2][1] == (summary, steps[-1]) and Recording.calls[-1][1] is True


def test_resume_shows_no_step_twice(reg, tmp_path):
    store = tmp_path / "mlruns"
    run_dir = tmp_path / "run"
    loggers = f"loggers=[tensorboard,{{name:mlflow,tracking_uri:'{store.as_uri()}'}},{{name:recording,label:x}}]"
    part = [LONGER, "checkpoint_every=2", loggers]
    assert run(reg, run_dir, *part, max_iterations=3) is None  # three iterations logged, checkpoint at two
    first = [rec["progress"] for rec in read_metrics(run_dir / "metrics.jsonl")]
    assert len(first) == 3 and len(events(run_dir).Scalars("return_mean")) == 3
    Recording.calls = []
    run(reg, run_dir, *part, resume=True)
    records = list(read_metrics(run_dir / "metrics.jsonl"))
    steps = [rec["progress"] for rec in records]
    assert steps[:3] == first and len(steps) == len(set(steps)) == 5
    assert Recording.calls[0] == ("start", (0, first[1], "x"))  # resumed from the checkpoint of iteration 2
    assert [c[1][1] for c in Recording.calls if c[0] == "record"] == steps[2:]

    acc = events(run_dir)
    for key in ("return_mean", "entropy", "iteration"):
        assert [e.step for e in acc.Scalars(key)] == steps, key
    assert [e.value for e in acc.Scalars("iteration")] == [float(r["iteration"]) for r in records]
    assert [h.step for h in acc.Histograms("sampled_returns")] == steps

    client = mlflow_client(store)
    run_id = json.loads((run_dir / "mlflow_run.json").read_text())["run_id"]
    assert len(client.search_runs([client.get_experiment_by_name("coopt").experiment_id])) == 1
    for key in ("return_mean", "iteration"):
        assert [m.step for m in client.get_metric_history(run_id, key)] == steps, key
    assert client.get_run(run_id).info.status == "FINISHED"


def test_no_loggers_and_a_failing_logger(reg, tmp_path):
    run(reg, tmp_path / "none", "loggers=[]")
    assert not (tmp_path / "none" / "tb").exists() and (tmp_path / "none" / "summary.json").exists()
    with pytest.warns(RuntimeWarning, match="run logger 'failing' failed to log an iteration .*ConnectionError"):
        run(reg, tmp_path / "failing", "loggers=[failing,tensorboard]")
    assert (tmp_path / "failing" / "summary.json").exists()  # the run went on, the other logger too
    assert len(events(tmp_path / "failing").Scalars("entropy")) == 1


@pytest.mark.parametrize("value, fragments", [
    ("[tensorbord]", ["Unknown run logger 'tensorbord'", "Did you mean 'tensorboard'?", "'mlflow'", "loggers=[]"]),
    ("tensorboard", ["loggers='tensorboard' is not a list", "loggers=[tensorboard,mlflow]"]),
    ("[tensorboard,tensorboard]", ["names the logger 'tensorboard' twice"]),
    ("[{name:tensorboard,folder:x}]", ["has no parameter 'folder'", "directory"]),
])
def test_bad_loggers_are_refused_before_anything_is_written(reg, tmp_path, value, fragments):
    with pytest.raises(CooptError) as err:
        run(reg, tmp_path / "run", f"loggers={value}")
    for fragment in fragments:
        assert fragment in str(err.value), (fragment, str(err.value))
    assert not (tmp_path / "run").exists()


def test_split_record():
    scalars, histograms = split_record({"iteration": 2, "progress": 100, "phase": "coopt", "ok": True, "loss": math.nan,
                                        "design_mean": [0.5, 2], "sampled_returns": [1.0, None, 3]})
    assert scalars == {"iteration": 2.0, "progress": 100.0, "design_mean/0": 0.5, "design_mean/1": 2.0}
    np.testing.assert_array_equal(histograms["sampled_returns"], [1.0, 3.0])


def test_mlflow_is_imported_only_when_a_run_names_it():
    code = ("import sys; from coopt_core.registry import Registry; import coopt_core.runner; "
            "Registry(load_entry_points=False).create('logger', 'mlflow'); assert 'mlflow' not in sys.modules")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).returncode == 0


def test_tensorboard_is_on_by_default(reg):
    assert list(compose_run_config(SMOKE, reg).loggers) == ["tensorboard"]
