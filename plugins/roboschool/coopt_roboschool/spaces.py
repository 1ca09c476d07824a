"""Design spaces ``hopper``, ``walker`` and ``ant``: Roboschool morphologies with continuous link sizes."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import ClassVar

import numpy as np
from coopt_robot.description import RobotDescription
from coopt_robot.spaces import KIND

from coopt_core.design_space import BoxDesignSpace, Design
from coopt_roboschool import robots

SCALE_BOUNDS = (0.5, 1.5)
"""Each parameter ranges over these multiples of its default value."""


class RoboschoolSpace(BoxDesignSpace):
    """A Roboschool morphology whose link lengths and radii are design parameters.

    Designs are float vectors (``names`` order); bounds are ``low_scale``-``high_scale`` times the
    Roboschool default, which is the default design. :meth:`to_robot` builds the robot.

    Args:
        low_scale: Lower bound as a multiple of the default.
        high_scale: Upper bound as a multiple of the default.
    """

    kind: ClassVar[str] = KIND
    param_names: ClassVar[Sequence[str]] = ()
    default_params: ClassVar[Sequence[float]] = ()
    builder: ClassVar[Callable[[np.ndarray], RobotDescription]]

    def __init__(self, low_scale: float = SCALE_BOUNDS[0], high_scale: float = SCALE_BOUNDS[1]) -> None:
        from coopt_core.errors import ConfigError

        if not 0 < low_scale < 1 < high_scale:
            raise ConfigError(
                f"Need 0 < low_scale < 1 < high_scale; got low_scale={low_scale}, high_scale={high_scale}."
            )
        default = np.asarray(self.default_params, dtype=np.float64)
        super().__init__(self.param_names, default * low_scale, default * high_scale, default)

    def to_robot(self, design: Design) -> RobotDescription:
        """The robot description of a design."""
        return type(self).builder(self.validate(design))


class HopperSpace(RoboschoolSpace):
    """Roboschool Hopper: length and radius of torso, thigh, leg and foot (8 parameters)."""

    param_names = robots.HOPPER_PARAMS
    default_params = robots.HOPPER_DEFAULT
    builder = staticmethod(robots.hopper)


class WalkerSpace(RoboschoolSpace):
    """Roboschool Walker2D: length and radius of torso, thigh, leg and foot, both legs alike (8 parameters)."""

    param_names = robots.WALKER_PARAMS
    default_params = robots.WALKER_DEFAULT
    builder = staticmethod(robots.walker)


class AntSpace(RoboschoolSpace):
    """Roboschool Ant: torso radius plus length and radius of 3 links of each of 4 legs (25 parameters)."""

    param_names = robots.ANT_PARAMS
    default_params = robots.ANT_DEFAULT
    builder = staticmethod(robots.ant)
