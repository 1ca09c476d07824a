"""``metrics.jsonl``: one JSON object per iteration, appended as the run goes."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from coopt_core.checkpoint import to_jsonable


class MetricsWriter:
    """Appends iteration records to a JSON-lines file, flushing each line.

    Args:
        path: The ``metrics.jsonl`` file.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def truncate(self, iterations: int) -> None:
        """Keep only the first ``iterations`` records (after resuming from a checkpoint)."""
        records = list(read_metrics(self.path))[:iterations]
        with open(self.path, "w") as fh:
            for rec in records:
                fh.write(json.dumps(rec) + "\n")

    def write(self, record: dict[str, Any]) -> None:
        """Append one record."""
        with open(self.path, "a") as fh:
            fh.write(json.dumps(to_jsonable(record)) + "\n")


def read_metrics(path: Path) -> Iterator[dict[str, Any]]:
    """Read the records of a ``metrics.jsonl`` file (a torn last line from a crash is skipped)."""
    if not path.exists():
        return
    with open(path, errors="replace") as fh:  # a damaged line is skipped, not a crash
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                yield json.loads(line)
            except json.JSONDecodeError:
                continue
