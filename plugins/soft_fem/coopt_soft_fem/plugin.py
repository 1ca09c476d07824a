"""coopt plugin entry point: soft crawler space, ``soft_fem`` simulator, ``crawl``, ``sac``, ``gibbs``, baselines."""

from __future__ import annotations

from coopt_core.hookspecs import Register, hookimpl


@hookimpl
def register_design_spaces(register: Register) -> None:
    from coopt_soft_fem.space import SoftCrawlerSpace

    register(SoftCrawlerSpace, name="soft_crawler",
             description="Disk with 8 slots for PneuNet legs on 3 regulators, 3-6 legs (6,972 designs; chapter 5).",
             defaults={"sim": "soft_fem", "task": "crawl", "algorithm": "soft_coopt", "trainer": "sac",
                       "distribution": "gibbs"})


@hookimpl
def register_simulators(register: Register) -> None:
    from coopt_soft_fem.simulator import SoftFemSimulator

    register(SoftFemSimulator, name="soft_fem",
             description="Our corotational FEM with modular POD + ECSW reduction (full or reduced order).",
             defaults={"task": "crawl"})


@hookimpl
def register_tasks(register: Register) -> None:
    from coopt_soft_fem.task import CrawlTask

    register(CrawlTask, name="crawl", description="Crawl forward for 20 s; reward = disk-centre distance in cm.")


@hookimpl
def register_trainers(register: Register) -> None:
    from coopt_soft_fem.sac import SACTrainer

    register(SACTrainer, name="sac",
             description="Soft actor-critic (twin Q, entropy tuning, replay) with the open-loop policy of chapter 5.")


@hookimpl
def register_distributions(register: Register) -> None:
    from coopt_soft_fem.gibbs import GibbsDistribution

    register(GibbsDistribution, name="gibbs",
             description="Gibbs distribution over a finite space, beta solved to follow an entropy schedule.")


@hookimpl
def register_algorithms(register: Register) -> None:
    from coopt_core.algorithms.coopt import CoOptimization
    from coopt_soft_fem.expert import ExpertGait

    register(CoOptimization, name="soft_coopt",
             description="The core 'coopt' loop with chapter 5's schedule (1 episode per sampled design).")
    register(ExpertGait, name="expert_gait",
             description="Baseline: the expert 4-leg crawler with an offset-sine gait, phase swept 0-180 deg.")


@hookimpl
def register_config_dirs() -> list[str]:
    return ["pkg://coopt_soft_fem.conf"]
