"""Tasks: what a simulated design is asked to do (reward, termination, terrain, ...)."""

from __future__ import annotations

from typing import Any


class Task:
    """A named task with parameters; simulators interpret it.

    Args:
        **params: Task parameters (terrain, incline, episode length, ...).

    Attributes:
        name: The registered name (set by the registry).
        params: The parameters given at construction.
    """

    name: str = ""

    def __init__(self, **params: Any) -> None:
        self.params = dict(params)

    @property
    def dt(self) -> float | None:
        """Seconds per control step, where the task fixes it (videos play at ``1 / dt`` frames a
        second); None (the default): the simulator decides."""
        return None

    @property
    def batch_lifetime(self) -> int | None:
        """Most control steps a trainer should step one batch before it builds a new one (e.g. so that
        a task that draws new obstacles for every batch shows new ones regularly); None (the
        default): a batch may live for the whole run."""
        return None

    def __repr__(self) -> str:
        return f"Task({self.name!r}, {self.params!r})"
