"""Conformance test suites for plugin authors.

Subclass a contract in your own tests and implement its ``make_*`` method; pytest then runs every
check of the contract against your component::

    from coopt_core.testing import DesignSpaceContract

    class TestMySpace(DesignSpaceContract):
        def make_space(self):
            return MySpace()

:class:`ControllerTrainerContract` and :class:`AlgorithmContract` check what a resumable run needs
of a trainer and of an algorithm (state round trips, seeding, resume equality); the helpers of
:mod:`coopt_core.testing.checks` (:func:`assert_same_state`, :class:`EpisodeCounter`, ...) serve
tests of their own; :mod:`coopt_core.testing.fingerprints` checks a device path against recorded CPU
numbers and across devices.
"""

from coopt_core.testing.algorithm_contracts import AlgorithmContract, resume_matches_uninterrupted
from coopt_core.testing.checks import EpisodeCounter, assert_same_state, run_records, run_summary, same_state
from coopt_core.testing.contracts import (
    DesignDistributionContract,
    DesignSpaceContract,
    DifferentiableSimulatorContract,
    EpisodicSimulatorContract,
    PluginContract,
)
from coopt_core.testing.trainer_contracts import ControllerTrainerContract, seed_globals

__all__ = [
    "AlgorithmContract",
    "ControllerTrainerContract",
    "DesignDistributionContract",
    "DesignSpaceContract",
    "DifferentiableSimulatorContract",
    "EpisodeCounter",
    "EpisodicSimulatorContract",
    "PluginContract",
    "assert_same_state",
    "resume_matches_uninterrupted",
    "run_records",
    "run_summary",
    "same_state",
    "seed_globals",
]
