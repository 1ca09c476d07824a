"""The ``locomotion`` task with Roboschool's defaults (see :class:`coopt_robot.locomotion.LocomotionTask`)."""

from coopt_robot.locomotion import LocomotionTask

__all__ = ["LocomotionTask"]
