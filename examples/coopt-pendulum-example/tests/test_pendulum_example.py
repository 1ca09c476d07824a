"""The example plugin checked with the core's conformance suites."""

import numpy as np
from coopt_pendulum_example.distribution import SquashedGaussian
from coopt_pendulum_example.plugin import SwingUp
from coopt_pendulum_example.simulator import PendulumEnv, PendulumSimulator
from coopt_pendulum_example.space import PendulumArmSpace

from coopt_core.testing import DesignDistributionContract, DesignSpaceContract, EpisodicSimulatorContract


class TestSpace(DesignSpaceContract):
    def make_space(self):
        space = PendulumArmSpace()
        space.name = "pendulum_arm"
        return space

    def invalid_designs(self):
        return [None, [1.0], [0.1, 1.0], [1.0, float("inf")]]


class TestSimulator(EpisodicSimulatorContract):
    def make_simulator(self):
        return PendulumSimulator()

    def make_space(self):
        return PendulumArmSpace()

    def make_task(self):
        task = SwingUp()
        task.name = "swing_up"
        return task


class TestDistribution(DesignDistributionContract):
    def make_distribution(self):
        space = PendulumArmSpace()
        space.name = "pendulum_arm"
        return SquashedGaussian(space)


def test_small_oscillation_period_matches_theory():
    env = PendulumEnv(length=1.0, mass=1.0, dt=0.001, horizon=10**6)
    env.reset(seed=0)
    env.theta, env.omega = 0.05, 0.0
    crossings, prev, t = [], env.theta, 0.0
    for _ in range(6000):
        env.step(np.zeros(1))
        t += env.dt
        if prev < 0 <= env.theta:
            crossings.append(t)
        prev = env.theta
    period = np.diff(crossings).mean()
    assert abs(period - 2 * np.pi * np.sqrt(1.0 / 9.81)) < 0.01
