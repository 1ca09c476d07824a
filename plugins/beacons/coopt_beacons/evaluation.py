"""The paper's evaluation protocol for a hard allocation: network inference and the kNN baseline."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from coopt_beacons.metrics import localization_metrics, per_location_rmse
from coopt_beacons.propagation import LocalizationTask, RFSignalModel
from coopt_core.device import to_numpy

PAPER_TEST_SPACING = 4.0
KNN_FEATURES = ("raw", "log")


@dataclass
class Evaluation:
    """Errors and metrics of one allocation + inference method on the dense test grid.

    Attributes:
        metrics: ``rmse``, ``worst_rmse``, ``fail_0.1``, ``fail_0.2`` (and ``k`` for kNN).
        location_rmse: RMSE per test location, ``(nx * ny,)``.
        grid_shape: ``(nx, ny)`` of the test grid.
        points: ``(nx * ny, 2)`` test locations (map units).
        extra: Further details (per-k results of kNN).
    """

    metrics: dict[str, float]
    location_rmse: np.ndarray
    grid_shape: tuple[int, int]
    points: np.ndarray
    extra: dict[str, Any] = field(default_factory=dict)


def protocol(task: LocalizationTask, model: RFSignalModel) -> dict[str, Any]:
    """A description of the test protocol used (for ``summary.json``)."""
    points, shape = model.plan.test_grid(task.test_spacing)
    scale = task.test_spacing / PAPER_TEST_SPACING
    note = "the paper's dense grid" if scale == 1 else (
        f"test grid {scale:g}x sparser per axis than the paper's (spacing {task.test_spacing:g} instead of "
        f"{PAPER_TEST_SPACING:g} file units), to fit the budget"
    )
    return {
        "test_spacing": task.test_spacing,
        "test_grid": list(shape),
        "test_locations": int(len(points)),
        "samples_per_location": task.samples_per_location,
        "worst_case_block": task.worst_case_block,
        "failure_thresholds": task.failure_thresholds,
        "note": note,
    }


def _errors_by_chunks(
    model: RFSignalModel, allocation: np.ndarray, points: np.ndarray, samples: int,
    predict: Any, generator: torch.Generator, chunk: int,
) -> np.ndarray:
    errors = np.empty((len(points), samples))
    for start in range(0, len(points), chunk):
        loc = torch.as_tensor(points[start:start + chunk], dtype=torch.float32, device=model.extent.device)
        sig = model.signals_hard(allocation, loc, generator, samples=samples)  # (S, b, C)
        pred = predict(sig.reshape(-1, sig.shape[-1])).reshape(samples, len(loc), 2)
        err = (pred - loc[None]).norm(dim=-1)  # (S, b)
        errors[start:start + len(loc)] = to_numpy(err.t().double())
    return errors


@torch.no_grad()
def evaluate_network(
    model: RFSignalModel, net: torch.nn.Module, allocation: np.ndarray, task: LocalizationTask,
    generator: torch.Generator, chunk: int = 200,
) -> Evaluation:
    """Evaluate ``net`` on ``allocation`` over the task's test grid (``samples_per_location`` each)."""
    points, shape = model.plan.test_grid(task.test_spacing)
    was_training = net.training
    net.eval()
    try:
        errors = _errors_by_chunks(model, allocation, points, task.samples_per_location, net, generator, chunk)
    finally:
        net.train(was_training)
    metrics = localization_metrics(errors, task.worst_case_block, task.failure_thresholds)
    metrics["beacons"] = int(np.count_nonzero(allocation))
    return Evaluation(metrics, per_location_rmse(errors), shape, points)


class KNNRegressor:
    """k-nearest-neighbour localization over a database of (signal, location) pairs.

    Args:
        signals: ``(N, C)`` database measurements.
        locations: ``(N, 2)`` their locations.
        features: ``"log"`` compares ``log(s + 1e-6)`` (received power in decibel-like units, as RSS
            fingerprinting does) or ``"raw"`` compares the powers themselves.
    """

    def __init__(self, signals: torch.Tensor, locations: torch.Tensor, features: str = "log") -> None:
        if features not in KNN_FEATURES:
            from coopt_core.errors import ConfigError

            raise ConfigError(f"kNN features '{features}' are unknown; valid options: 'raw', 'log'.")
        self.features = features
        self.db = self._feat(signals.float())
        self.db_sq = (self.db * self.db).sum(1)
        self.locations = locations.float()

    def _feat(self, s: torch.Tensor) -> torch.Tensor:
        return torch.log(s + 1e-6) if self.features == "log" else s

    @torch.no_grad()
    def neighbours(self, signals: torch.Tensor, k: int) -> torch.Tensor:
        """Indices ``(Q, k)`` of the ``k`` nearest database entries, nearest first."""
        q = self._feat(signals.float())
        out = []
        step = max(1, int(2e7 // max(1, len(self.db))))
        for s in range(0, len(q), step):
            qq = q[s:s + step]
            d = (qq * qq).sum(1, keepdim=True) - 2.0 * qq @ self.db.t() + self.db_sq[None]
            out.append(torch.topk(d, k, dim=1, largest=False, sorted=True).indices)
        return torch.cat(out)

    def predict_all(self, signals: torch.Tensor, ks: Sequence[int]) -> dict[int, torch.Tensor]:
        """Predictions ``(Q, 2)`` for every ``k`` in ``ks`` (one neighbour search)."""
        idx = self.neighbours(signals, max(ks))
        locs = self.locations[idx]  # (Q, kmax, 2)
        return {int(k): locs[:, :k].mean(1) for k in ks}


@torch.no_grad()
def evaluate_knn(
    model: RFSignalModel, allocation: np.ndarray, task: LocalizationTask, generator: torch.Generator,
    database: int = 20000, ks: Sequence[int] = (1, 5, 10, 20), features: str = "log", chunk: int = 100,
) -> Evaluation:
    """kNN inference on ``allocation``: database of ``database`` random (signal, location) pairs, best k."""
    db_loc = model.sample_locations(int(database), generator)
    db_sig = model.signals_hard(allocation, db_loc, generator)[0]
    knn = KNNRegressor(db_sig, db_loc, features)
    points, shape = model.plan.test_grid(task.test_spacing)
    samples = task.samples_per_location
    errors = {int(k): np.empty((len(points), samples)) for k in ks}
    for start in range(0, len(points), chunk):
        loc = torch.as_tensor(points[start:start + chunk], dtype=torch.float32, device=model.extent.device)
        sig = model.signals_hard(allocation, loc, generator, samples=samples)
        preds = knn.predict_all(sig.reshape(-1, sig.shape[-1]), ks)
        for k, pred in preds.items():
            err = (pred.reshape(samples, len(loc), 2) - loc[None]).norm(dim=-1)
            errors[k][start:start + len(loc)] = to_numpy(err.t().double())
    per_k = {k: localization_metrics(e, task.worst_case_block, task.failure_thresholds) for k, e in errors.items()}
    best = min(per_k, key=lambda k: per_k[k]["rmse"])
    metrics = {**per_k[best], "k": best, "beacons": int(np.count_nonzero(allocation))}
    return Evaluation(metrics, per_location_rmse(errors[best]), shape, points,
                      extra={"per_k": {str(k): v for k, v in per_k.items()}, "database": int(database),
                             "features": features})
