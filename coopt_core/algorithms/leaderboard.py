"""The best designs seen during a run, kept as JSON so that checkpoints stay plain data."""

from __future__ import annotations

import json
from typing import Any

from coopt_core.design_space import Design, DesignSpace


class Leaderboard:
    """Keeps the ``k`` best ``(design, score)`` pairs, one entry per distinct design (its best score).

    Args:
        space: Serializes designs.
        k: How many to keep.
    """

    def __init__(self, space: DesignSpace, k: int = 5) -> None:
        self.space = space
        self.k = int(k)
        self.entries: dict[str, float] = {}

    def add(self, design: Design, score: float) -> None:
        """Record a score for a design (NaN scores are ignored)."""
        if score != score:  # NaN
            return
        key = json.dumps(self.space.to_json(design), sort_keys=True)
        if key not in self.entries or score > self.entries[key]:
            self.entries[key] = float(score)
        if len(self.entries) > 4 * self.k:
            self.entries = dict(sorted(self.entries.items(), key=lambda kv: -kv[1])[: self.k])

    def top(self) -> list[tuple[Design, float]]:
        """The best designs, best first."""
        best = sorted(self.entries.items(), key=lambda kv: -kv[1])[: self.k]
        return [(self.space.from_json(json.loads(key)), score) for key, score in best]

    @property
    def best_score(self) -> float | None:
        """The best score so far."""
        return max(self.entries.values()) if self.entries else None

    def state_dict(self) -> dict[str, Any]:
        """Plain-data state."""
        return {"k": self.k, "entries": dict(self.entries)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        self.k = int(state["k"])
        self.entries = {str(k): float(v) for k, v in state["entries"].items()}
