"""Helpers of the beacon benchmarks: run one configuration through the real runner, collect its summary."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from coopt_core.config import compose_run_config
from coopt_core.registry import get_registry
from coopt_core.runner import Run

REPO = Path(__file__).resolve().parents[2]
MAP1 = REPO.parent / "shared" / "maps" / "map1.txt"


def run(label: str, overrides: list[str], out_dir: Path) -> dict[str, Any]:
    """Run ``coopt run <overrides>`` in ``out_dir/label``; return a row of results."""
    cfg = compose_run_config(overrides, get_registry())
    run_dir = out_dir / label
    start = time.perf_counter()
    result = Run(cfg, run_dir).execute()
    assert result is not None
    wall = time.perf_counter() - start
    row = {"label": label, "overrides": overrides, "wall_s": round(wall, 1), **result.extra}
    (run_dir / "row.json").write_text(json.dumps(row, indent=2, default=str))
    print(f"== {label}: {wall:.0f}s", file=sys.stderr, flush=True)
    return row


def fmt_row(label: str, inference: str, m: dict[str, Any]) -> str:
    """A markdown table row: beacons, RMSE, worst-case RMSE, failure rates."""
    return (f"| {label} | {inference} | {int(m['beacons'])} | {m['rmse']:.4f} | {m['worst_rmse']:.4f} | "
            f"{100 * m['fail_0.1']:.2f}% | {100 * m['fail_0.2']:.2f}% |")
