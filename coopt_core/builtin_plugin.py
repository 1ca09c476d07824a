"""The core's own components, registered through the same hooks as any plugin."""

from __future__ import annotations

from coopt_core.algorithms import CoOptimization, FixedDesign, RandomSearch
from coopt_core.distribution import UniformDistribution
from coopt_core.hookspecs import Register, hookimpl
from coopt_core.loggers.mlflow import MlflowLogger
from coopt_core.loggers.tensorboard import TensorBoardLogger


@hookimpl
def register_algorithms(register: Register) -> None:
    register(CoOptimization, name="coopt",
             description="Joint design and control optimization (thesis algorithms 1-3).")
    register(FixedDesign, name="fixed_design", description="Baseline: train a controller for one fixed design.")
    register(RandomSearch, name="random_search",
             description="Baseline: random designs, one controller each, equal budget.")


@hookimpl
def register_distributions(register: Register) -> None:
    register(UniformDistribution, name="uniform", description="The space's own sampler; nothing is learned.")


@hookimpl
def register_loggers(register: Register) -> None:
    register(TensorBoardLogger, name="tensorboard",
             description="TensorBoard event files in the run directory (tb/): tensorboard --logdir runs/.")
    register(MlflowLogger, name="mlflow",
             description="An MLflow run per coopt run, on a local file: store or a tracking server.")
