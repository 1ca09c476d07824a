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

    def __repr__(self) -> str:
        return f"Task({self.name!r}, {self.params!r})"
