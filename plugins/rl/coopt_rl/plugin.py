"""coopt plugin entry point: the ``ppo`` trainer, the ``mlp`` controller, the ``gmm`` distribution,
``cmaes`` and ``bayesopt``."""

from __future__ import annotations

from coopt_core.hookspecs import Register, hookimpl


@hookimpl
def register_trainers(register: Register) -> None:
    from coopt_rl.trainer import DEFAULT_CONTROLLER, PPOTrainer

    register(PPOTrainer, name="ppo",
             description="Design-conditioned PPO (GAE, clipped surrogate, KL-adaptive lr, normalization).",
             defaults={"controller": DEFAULT_CONTROLLER})


@hookimpl
def register_controllers(register: Register) -> None:
    from coopt_rl.policy import mlp_policy

    register(mlp_policy, name="mlp",
             description="Design-conditioned Gaussian MLP actor-critic (normalized observations + design features).")


@hookimpl
def register_distributions(register: Register) -> None:
    from coopt_rl.gmm import GMMDistribution

    register(GMMDistribution, name="gmm",
             description="Gaussian mixture over a bounded continuous design space, with pruning (chapter 3).")


@hookimpl
def register_algorithms(register: Register) -> None:
    from coopt_rl.design_search import CMAES, BayesOpt

    register(CMAES, name="cmaes", description="Baseline: CMA-ES over designs, one controller per design.")
    register(BayesOpt, name="bayesopt",
             description="Baseline: Bayesian optimization (Optuna GP) over designs, one controller per design.")


@hookimpl
def register_config_dirs() -> list[str]:
    return ["pkg://coopt_rl.conf"]
