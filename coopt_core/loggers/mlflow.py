"""The ``mlflow`` run logger: one MLflow run per coopt run, on a local ``file:`` store or any server.

``mlflow`` (``pip install mlflow-skinny``, the client only, or the extra ``coopt-core[mlflow]``) is
imported only when a run names this logger. The MLflow run's id is kept in the run directory
(``mlflow_run.json``), so that ``coopt resume`` continues the same MLflow run.
"""

from __future__ import annotations

import importlib.util
import json
import os
import time
from pathlib import Path
from typing import Any

from coopt_core.checkpoint import write_json
from coopt_core.errors import ConfigError
from coopt_core.loggers.base import RunLogger, flatten_config

RUN_FILE = "mlflow_run.json"
ALLOW_FILE_STORE = "MLFLOW_ALLOW_FILE_STORE"
BATCH = 100
"""Most params (and metrics) per ``log_batch`` request (MLflow's limit for params)."""


class MlflowLogger(RunLogger):
    """Logs the run's config as params, each record's numbers as metrics (step: the run's progress),
    the summary as metrics ``summary/KEY`` and the artifact ``summary.json``.

    A resumed run continues the same MLflow run and leaves out the records the interrupted part had
    already logged (the resumed run computes the same ones again), so no step is logged twice.

    Args:
        tracking_uri: Where MLflow stores runs, e.g. ``http://host:5000``, ``sqlite:///mlflow.db`` or a
            folder, ``file:///abs/path/mlruns`` (MLflow 3 refuses its file store unless
            ``MLFLOW_ALLOW_FILE_STORE=true``; a ``file:`` URI named here sets it where the environment
            does not say otherwise); None: MLflow's own default (the environment variable
            ``MLFLOW_TRACKING_URI``, else its local store).
        experiment: The MLflow experiment the run goes into (created when missing).
    """

    def __init__(self, tracking_uri: str | None = None, experiment: str = "coopt") -> None:
        if not experiment:
            raise ConfigError("The mlflow logger's experiment must be a name, e.g. experiment=coopt.")
        if importlib.util.find_spec("mlflow") is None:  # refused before the run writes anything
            raise ConfigError("The run logger 'mlflow' needs MLflow's client: pip install mlflow-skinny "
                              "(or leave mlflow out of loggers=[...]).")
        self.tracking_uri = tracking_uri
        self.experiment = experiment
        self._client: Any = None
        self._run_id = ""
        self._logged_up_to = -1

    def _start(self, run_dir: Path, config: dict[str, Any], resume_step: int | None) -> None:
        from mlflow.tracking import MlflowClient

        if self.tracking_uri is not None and self.tracking_uri.startswith("file:"):
            # a local folder was asked for by name: MLflow 3 keeps its file store only on request
            os.environ.setdefault(ALLOW_FILE_STORE, "true")
        self._client = MlflowClient(tracking_uri=self.tracking_uri)
        uri = str(self._client.tracking_uri)
        known = _read_run_file(run_dir / RUN_FILE)
        if resume_step is not None and known.get("tracking_uri") == uri and known.get("run_id"):
            self._run_id = str(known["run_id"])
            self._client.update_run(self._run_id, status="RUNNING")
            history = self._client.get_metric_history(self._run_id, "progress")
            self._logged_up_to = max((int(m.step) for m in history), default=-1)
            return
        experiment = self._client.get_experiment_by_name(self.experiment)
        experiment_id = (experiment.experiment_id if experiment is not None
                         else self._client.create_experiment(self.experiment))
        tags = {"coopt.run_dir": str(run_dir.resolve()),
                **{f"coopt.{g}": str(_name(config.get(g))) for g in ("space", "sim", "algorithm") if config.get(g)}}
        run = self._client.create_run(experiment_id, run_name=run_dir.name, tags=tags)
        self._run_id = run.info.run_id
        write_json(run_dir / RUN_FILE, {"tracking_uri": uri, "experiment_id": experiment_id, "run_id": self._run_id})
        from mlflow.entities import Param

        params = [Param(k, str(v)[:6000]) for k, v in flatten_config(config).items()]
        for i in range(0, len(params), BATCH):
            self._client.log_batch(self._run_id, params=params[i : i + BATCH])

    def _log_record(self, record: dict[str, Any], step: int) -> None:
        if step > self._logged_up_to:  # else the interrupted part of a resumed run logged it
            super()._log_record(record, step)

    def _log_scalars(self, scalars: dict[str, float], step: int) -> None:
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        metrics = [Metric(key, value, now, step) for key, value in scalars.items()]
        for i in range(0, len(metrics), BATCH):
            self._client.log_batch(self._run_id, metrics=metrics[i : i + BATCH])

    def _log_summary(self, summary: dict[str, Any], step: int) -> None:
        super()._log_summary(summary, step)
        self._client.log_dict(self._run_id, summary, "summary.json")

    def _close(self, finished: bool) -> None:
        if self._client is not None and self._run_id:
            self._client.set_terminated(self._run_id, status="FINISHED" if finished else "KILLED")
        self._client = None


def _name(node: Any) -> Any:
    return node.get("name", node) if isinstance(node, dict) else node


def _read_run_file(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}
