"""The paper's localization metrics: RMSE, worst-case RMSE, failure rates."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def localization_metrics(
    errors: np.ndarray, block: int = 20, thresholds: Sequence[float] = (0.1, 0.2)
) -> dict[str, float]:
    """Metrics of location errors ``(locations, samples)`` (Euclidean distances, map units).

    - ``rmse``: root mean squared error over all samples at all locations.
    - ``worst_rmse``: per location, the largest squared error within each block of ``block``
      samples, averaged over locations and blocks, then square-rooted.
    - ``fail_<t>``: fraction of samples whose error exceeds ``t``.

    Args:
        errors: ``(N, S)`` errors, ``S`` a multiple of ``block``.
        block: Samples per worst-case block (paper: 20).
        thresholds: Failure distances (paper: 0.1 and 0.2).
    """
    err = np.asarray(errors, dtype=np.float64)
    if err.ndim != 2 or err.shape[1] % block:
        raise ValueError(f"errors must be (locations, samples) with samples a multiple of {block}; got {err.shape}")
    sq = err**2
    out = {
        "rmse": float(np.sqrt(sq.mean())),
        "worst_rmse": float(np.sqrt(sq.reshape(err.shape[0], -1, block).max(axis=2).mean())),
    }
    for t in thresholds:
        out[f"fail_{t:g}"] = float((err > t).mean())
    return out


def per_location_rmse(errors: np.ndarray) -> np.ndarray:
    """RMSE at each location over its samples, ``(N,)``."""
    err = np.asarray(errors, dtype=np.float64)
    return np.sqrt((err**2).mean(axis=1))
