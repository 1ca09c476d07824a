"""How simulators get a robot out of an ``"articulated"`` design space.

A design space of kind ``"articulated"`` implements ``to_robot(design) -> RobotDescription``
(see :class:`ArticulatedSpace`); simulators call :func:`robot_of`. A space with a bound on its designs'
sizes also implements :class:`BoundedArticulatedSpace`. A design that already is a
:class:`~coopt_robot.description.RobotDescription` is used as it is.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from coopt_core.errors import IncompatibleComponentsError
from coopt_robot.description import RobotDescription

KIND = "articulated"
"""The design kind of spaces that produce robot descriptions."""


@runtime_checkable
class ArticulatedSpace(Protocol):
    """A design space whose designs compile to robot descriptions."""

    name: str

    def to_robot(self, design: Any) -> RobotDescription:
        """The robot of a (validated) design."""
        ...


@runtime_checkable
class BoundedArticulatedSpace(Protocol):
    """An articulated space whose designs' locomotion observations and actions have an upper bound
    (e.g. a graph grammar's): the rigid simulators then declare padded sizes that every batch of it
    fits (:meth:`~coopt_core.simulator.EpisodicSimulator.padded_sizes`), so one policy sees any mix of
    designs. Spaces without a bound need every design to have the default design's sizes."""

    def padded_sizes(self, torso_dim: int = 8) -> tuple[int, int]:
        """Upper bounds ``(observation size, action size)`` of the torso, joint and foot observations."""
        ...


def robot_of(space: Any, design: Any) -> RobotDescription:
    """The validated robot description of ``design`` from ``space``.

    Raises:
        IncompatibleComponentsError: if the space cannot produce robot descriptions.
    """
    if isinstance(design, RobotDescription):
        return design.validate()
    if not isinstance(space, ArticulatedSpace):
        raise IncompatibleComponentsError(
            f"Design space '{getattr(space, 'name', space)}' has kind '{KIND}' but no to_robot(design) method; "
            "articulated spaces must return a coopt_robot.RobotDescription from it."
        )
    return space.to_robot(design).validate()
