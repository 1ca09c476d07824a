"""Conformance test suites for plugin authors.

Subclass a contract in your own tests and implement its ``make_*`` method; pytest then runs every
check of the contract against your component::

    from coopt_core.testing import DesignSpaceContract

    class TestMySpace(DesignSpaceContract):
        def make_space(self):
            return MySpace()
"""

from coopt_core.testing.contracts import (
    DesignDistributionContract,
    DesignSpaceContract,
    DifferentiableSimulatorContract,
    EpisodicSimulatorContract,
    PluginContract,
)

__all__ = [
    "DesignDistributionContract",
    "DesignSpaceContract",
    "DifferentiableSimulatorContract",
    "EpisodicSimulatorContract",
    "PluginContract",
]
