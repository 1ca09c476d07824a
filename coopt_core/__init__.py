"""coopt: co-optimization of robot design and control.

The core defines the interfaces every plugin implements and the loop that joins them; see
``docs/architecture.md``.
"""

from coopt_core.algorithm import Algorithm, RunResult
from coopt_core.batch import BatchStep, DesignBatchEnv, EpisodeRecord, SerialDesignBatchEnv, ShardedDesignBatchEnv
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
    "RunResult", "SerialDesignBatchEnv", "ShardedDesignBatchEnv", "Simulator", "Task", "TrainResult",
    "UniformDistribution",
    "UnknownComponentError", "hookimpl",
]
