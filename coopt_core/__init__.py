"""coopt: co-optimization of robot design and control.

The core defines the interfaces every plugin implements and the loop that joins them; see
``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

# The names below are imported on first use (PEP 562), so that `import coopt_core` (the CLI, shell
# completion) does not pay for torch until a command needs it.
_EXPORTS = {
    "Algorithm": "algorithm", "RunResult": "algorithm",
    "BatchStep": "batch", "DesignBatchEnv": "batch", "EpisodeRecord": "batch", "SerialDesignBatchEnv": "batch",
    "ShardedDesignBatchEnv": "batch", "SnapshotEnv": "batch",
    "Controller": "controller",
    "BoxDesignSpace": "design_space", "Design": "design_space", "DesignSpace": "design_space",
    "FiniteDesignSpace": "design_space",
    "DesignDistribution": "distribution", "UniformDistribution": "distribution",
    "ConfigError": "errors", "CooptError": "errors", "IncompatibleComponentsError": "errors",
    "InvalidDesignError": "errors", "UnknownComponentError": "errors",
    "hookimpl": "hookspecs",
    "RunContext": "run_context",
    "DifferentiableSimulator": "simulator", "EpisodicSimulator": "simulator", "Simulator": "simulator",
    "Task": "task",
    "ControllerTrainer": "trainer", "TrainResult": "trainer",
}


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'coopt_core' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"coopt_core.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


if TYPE_CHECKING:
    from coopt_core.algorithm import Algorithm, RunResult
    from coopt_core.batch import (
        BatchStep,
        DesignBatchEnv,
        EpisodeRecord,
        SerialDesignBatchEnv,
        ShardedDesignBatchEnv,
        SnapshotEnv,
    )
    from coopt_core.controller import Controller
    from coopt_core.design_space import BoxDesignSpace, Design, DesignSpace, FiniteDesignSpace
    from coopt_core.distribution import DesignDistribution, UniformDistribution
    from coopt_core.errors import (
        ConfigError,
        CooptError,
        IncompatibleComponentsError,
        InvalidDesignError,
        UnknownComponentError,
    )
    from coopt_core.hookspecs import hookimpl
    from coopt_core.run_context import RunContext
    from coopt_core.simulator import DifferentiableSimulator, EpisodicSimulator, Simulator
    from coopt_core.task import Task
    from coopt_core.trainer import ControllerTrainer, TrainResult

__version__ = "0.1.0"

__all__ = [
    "Algorithm", "BatchStep", "BoxDesignSpace", "ConfigError", "Controller", "ControllerTrainer", "CooptError",
    "Design", "DesignBatchEnv", "DesignDistribution", "DesignSpace", "DifferentiableSimulator", "EpisodeRecord",
    "EpisodicSimulator", "FiniteDesignSpace", "IncompatibleComponentsError", "InvalidDesignError", "RunContext",
    "RunResult", "SerialDesignBatchEnv", "ShardedDesignBatchEnv", "Simulator", "SnapshotEnv", "Task", "TrainResult",
    "UniformDistribution",
    "UnknownComponentError", "hookimpl",
]
