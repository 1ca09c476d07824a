"""Hook implementations: what this plugin contributes to coopt."""

from __future__ import annotations

from coopt_core import Task, hookimpl
from coopt_pendulum_example.distribution import SquashedGaussian
from coopt_pendulum_example.simulator import PendulumSimulator
from coopt_pendulum_example.space import PendulumArmSpace
from coopt_pendulum_example.trainer import CrossEntropyTrainer


class SwingUp(Task):
    """Swing the pendulum up and balance it.

    Args:
        horizon: Steps per episode.
    """

    def __init__(self, horizon: int = 100) -> None:
        super().__init__(horizon=horizon)


@hookimpl
def register_design_spaces(register):
    register(PendulumArmSpace, name="pendulum_arm", description="Arm length and bob mass of a pendulum.",
             defaults={"task": "swing_up", "algorithm": "coopt", "trainer": "cem", "distribution": "squashed_gaussian"})


@hookimpl
def register_simulators(register):
    register(PendulumSimulator, name="pendulum", description="Torque-limited pendulum (pure numpy).")


@hookimpl
def register_tasks(register):
    register(SwingUp, name="swing_up", description="Swing up and balance.")


@hookimpl
def register_trainers(register):
    register(CrossEntropyTrainer, name="cem", description="Cross-entropy method over a linear policy.")


@hookimpl
def register_distributions(register):
    register(SquashedGaussian, name="squashed_gaussian", description="Diagonal Gaussian squashed into the box.")


@hookimpl
def register_config_dirs():
    return ["pkg://coopt_pendulum_example.conf"]
