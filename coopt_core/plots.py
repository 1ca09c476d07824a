"""Generic plots of a run's ``metrics.jsonl`` (plugins add their own in ``write_artifacts``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from coopt_core.metrics import read_metrics

PREFERRED = ("return_mean", "return_max", "loss", "rmse", "entropy")
"""Metrics drawn first when the algorithm names none (:attr:`~coopt_core.algorithm.Algorithm.plotted_metrics`)."""
SKIP = {"iteration", "wall_time", "env_steps", "progress"}


def _save(fig: Any, run_dir: Path, name: str) -> Path:
    """Lay out ``fig``, write it to ``plots/name`` in the run directory and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = run_dir / "plots" / name
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _numeric_series(records: list[dict[str, Any]]) -> dict[str, list[tuple[float, float]]]:
    series: dict[str, list[tuple[float, float]]] = {}
    for rec in records:
        x = rec.get("progress", rec.get("iteration", 0))
        for key, value in rec.items():
            if key in SKIP or isinstance(value, bool) or not isinstance(value, (int, float)):
                continue
            if math.isfinite(value):
                series.setdefault(key, []).append((float(x), float(value)))
    return series


def plot_metrics(run_dir: Path, unit: str = "iterations", max_panels: int = 6,
                 preferred: Sequence[str] = ()) -> Path | None:
    """Draw the main scalar metrics against progress into ``plots/metrics.png``; return its path.

    Args:
        run_dir: The run directory.
        unit: What the x axis counts.
        max_panels: Most panels.
        preferred: Metrics drawn first (then :data:`PREFERRED`, then the others by name).
    """
    records = list(read_metrics(run_dir / "metrics.jsonl"))
    series = _numeric_series(records)
    if not series:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = list(dict.fromkeys([*preferred, *PREFERRED]))
    keys = [k for k in first if k in series] + sorted(k for k in series if k not in first)
    keys = keys[:max_panels]
    cols = min(3, len(keys))
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, key in zip(axes.flat, keys):
        xs, ys = zip(*series[key])
        ax.plot(xs, ys, lw=1.5)
        ax.set_title(key)
        ax.set_xlabel(unit)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    return _save(fig, run_dir, "metrics.png")


def plot_sampled_returns(run_dir: Path, bins: int = 30) -> Path | None:
    """Histogram of the returns of sampled designs over training (the thesis's figure 3.3 style)."""
    records = list(read_metrics(run_dir / "metrics.jsonl"))
    points = [
        (rec.get("progress", i), r)
        for i, rec in enumerate(records)
        for r in rec.get("sampled_returns", []) or []
        if r is not None
    ]
    if len(points) < 2:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    xs, ys = np.array(points, dtype=float).T
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.hist2d(xs, ys, bins=bins, cmap="viridis")
    ax.set_xlabel("env steps")
    ax.set_ylabel("return of sampled design")
    ax.set_title("Returns of designs sampled over training")
    return _save(fig, run_dir, "sampled_returns.png")


def plot_weighted_returns(run_dir: Path, bins: int = 40) -> Path | None:
    """Returns weighted by the design distribution over training (the thesis's figure 5.5).

    Reads the ``weighted_return_values`` / ``weighted_return_weights`` pairs that a distribution
    reports from ``update`` (each design's latest return and its probability, binned), and draws
    them as a histogram per iteration, with the highest return so far (``design_return_max``) as a line.
    """
    records = list(read_metrics(run_dir / "metrics.jsonl"))
    rows = [(rec.get("progress", i), rec["weighted_return_values"], rec["weighted_return_weights"],
             rec.get("design_return_max", max(rec["weighted_return_values"])))
            for i, rec in enumerate(records) if rec.get("weighted_return_values")]
    if len(rows) < 2:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    xs = np.concatenate([np.full(len(v), x, dtype=float) for x, v, _, _ in rows])
    ys = np.concatenate([np.asarray(v, dtype=float) for _, v, _, _ in rows])
    ws = np.concatenate([np.asarray(w, dtype=float) for _, _, w, _ in rows])
    steps = np.array([x for x, _, _, _ in rows], dtype=float)
    edges = np.concatenate([[steps[0] - 0.5 * (steps[1] - steps[0])], 0.5 * (steps[1:] + steps[:-1]),
                            [steps[-1] + 0.5 * (steps[-1] - steps[-2])]])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.hist2d(xs, ys, bins=[edges, np.linspace(ys.min(), ys.max() + 1e-9, bins + 1)], weights=ws,
              cmap="viridis", cmin=1e-4)
    ax.plot(steps, np.maximum.accumulate([best for _, _, _, best in rows]), c="tab:blue", lw=1.5,
            label="highest return so far")
    ax.set_xlabel("env steps")
    ax.set_ylabel("return")
    ax.set_title("Returns weighted by the design distribution")
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, run_dir, "weighted_returns.png")
