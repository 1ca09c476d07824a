"""The crawl task: distance travelled forward by the disk's centre."""

from __future__ import annotations

from typing import Any

import numpy as np

from coopt_core.errors import ConfigError
from coopt_core.task import Task


class CrawlTask(Task):
    """Crawl forward on a flat floor.

    Args:
        episode_seconds: Episode length (s).
        forward_angle: Direction of "forward" in degrees from slot 0 (22.5: between slots 0 and 1,
            so the symmetric baseline's fore legs sit at +-22.5 deg).
        **params: Further parameters kept in :attr:`params`.
    """

    def __init__(self, episode_seconds: float = 20.0, forward_angle: float = 22.5, **params: Any) -> None:
        if not episode_seconds > 0:
            raise ConfigError(f"task.episode_seconds must be > 0; got {episode_seconds!r}.")
        super().__init__(episode_seconds=float(episode_seconds), forward_angle=float(forward_angle), **params)
        self.episode_seconds = float(episode_seconds)
        self.forward_angle = float(forward_angle)

    @property
    def forward(self) -> np.ndarray:
        """Unit vector ``(2,)`` of the forward direction in the floor plane."""
        angle = np.radians(self.forward_angle)
        return np.array([np.cos(angle), np.sin(angle)])
