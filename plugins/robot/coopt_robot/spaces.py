"""How simulators get a robot out of an ``"articulated"`` design space.

A design space of kind ``"articulated"`` implements ``to_robot(design) -> RobotDescription``
(see :class:`ArticulatedSpace`); simulators call :func:`robot_of`. A design that already is a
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


def robot_of(space: Any, design: Any) -> RobotDescription:
    """The validated robot description of ``design`` from ``space``.

    Raises:
        IncompatibleComponentsError: if the space cannot produce robot descriptions.
    """
    if isinstance(design, RobotDescription):
        return design.validate()
    to_robot = getattr(space, "to_robot", None)
    if to_robot is None:
        raise IncompatibleComponentsError(
            f"Design space '{getattr(space, 'name', space)}' has kind '{KIND}' but no to_robot(design) method; "
            "articulated spaces must return a coopt_robot.RobotDescription from it."
        )
    return to_robot(design).validate()
