"""The core's conformance suites applied to this plugin."""

from __future__ import annotations

from coopt_rl.gmm import GMMDistribution

from coopt_core.design_space import BoxDesignSpace
from coopt_core.testing.contracts import DesignDistributionContract, PluginContract


class TestGMMContract(DesignDistributionContract):
    def make_distribution(self) -> GMMDistribution:
        space = BoxDesignSpace(["a", "b", "c"], [0.1, -2.0, 5.0], [0.5, 2.0, 50.0])
        space.name = "box3"
        return GMMDistribution(space, seed=1)


class TestRLPlugin(PluginContract):
    plugin_name = "rl"
