"""The design space: a pendulum's arm length and bob mass."""

from __future__ import annotations

from coopt_core import BoxDesignSpace


class PendulumArmSpace(BoxDesignSpace):
    """Arm length (m) and bob mass (kg) of a torque-limited pendulum.

    Args:
        max_length: Upper bound of the arm length.
        max_mass: Upper bound of the bob mass.
    """

    kind = "pendulum"  # only simulators that accept "pendulum" designs can run it

    def __init__(self, max_length: float = 1.5, max_mass: float = 2.0) -> None:
        super().__init__(names=["length", "mass"], low=[0.3, 0.2], high=[max_length, max_mass], default=[1.0, 1.0])
