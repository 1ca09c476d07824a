"""Gymnasium registration: ``coopt/SoftCrawler-v0``, one soft crawler design on our FEM.

::

    import gymnasium as gym
    import coopt_soft_fem  # registers the id
    env = gym.make("coopt/SoftCrawler-v0", design=(1, 1, 0, 0, 2, 2, 0, 0), mode="reduced")
    envs = gym.make_vec("coopt/SoftCrawler-v0", vectorization_mode="vector_entry_point",
                        designs=[(1, 1, 0, 0, 2, 2, 0, 0), (1, 0, 2, 0, 3, 0, 0, 0)])

Keywords: ``design``, the 8 leg slots (0: empty, r: a PneuNet on regulator r of 1-3; 3-6 legs;
default the expert baseline ``(1, 1, 0, 0, 2, 2, 0, 0)``); ``mode``, ``"reduced"`` (the shipped
model-order reduction, default) or ``"full"`` (full-order FEM, about 10x slower); ``seed``; and the
``crawl`` task's ``forward_angle``. An action is the 3 regulators' target pressures in kPa (0-90),
held for one control period of 1 s; an episode lasts ``max_episode_steps`` periods (the task's 20 s:
20 steps); the reward is the forward distance of the disk centre in cm.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import register, registry

from coopt_core.gym_vector import parameter_default
from coopt_soft_fem.simulator import SoftFemSimulator
from coopt_soft_fem.task import CrawlTask

ENV_ID = "coopt/SoftCrawler-v0"
SPACE, SIM, TASK = "soft_crawler", "soft_fem", "crawl"
MAX_EPISODE_STEPS: int = round(parameter_default(CrawlTask, "episode_seconds")
                               / parameter_default(SoftFemSimulator, "control_period"))
"""The registered ``max_episode_steps``: the crawl task's 20 s in control periods of 1 s."""

ENV_KEYWORDS = ("design", "mode", "seed", "render_mode")
VECTOR_KEYWORDS = ("num_envs", "design", "designs", "mode", "seed", "max_episode_steps", "workers", "executor")
REFUSED = {"episode_seconds": "the episode length of a gymnasium id is gymnasium's max_episode_steps (in "
                              "control periods of 1 s), e.g. gym.make(id, max_episode_steps=10)."}


def _components(sim_params: dict[str, Any], task_params: dict[str, Any], max_steps: int,
                own: tuple[str, ...]) -> tuple[Any, Any, Any]:
    from coopt_core.gym_vector import check_keywords, named_parameters
    from coopt_core.registry import get_registry

    reg = get_registry()
    check_keywords(ENV_ID, task_params, own, TASK, named_parameters(reg.get("task", TASK).factory), REFUSED)
    space = reg.create("space", SPACE)
    simulator = reg.create("sim", SIM, sim_params)
    task = reg.create("task", TASK, {**task_params, "episode_seconds": max_steps * simulator.control_period})
    return space, simulator, task


def _design(space: Any, design: Any) -> Any:
    return space.default() if design is None else design


def make_env(design: Any = None, mode: str = "reduced", seed: int | None = None, render_mode: str | None = None,
             **task_params: Any) -> gym.Env:
    """Build the env of one crawler design (the entry point of ``coopt/SoftCrawler-v0``).

    The task has no length of its own: gymnasium's ``TimeLimit`` (``max_episode_steps``) ends episodes.

    Raises:
        ConfigError: For a render mode (the crawler env does not render), an unknown mode, a keyword
            that neither the env nor the task takes ("Did you mean ...?"), or ``episode_seconds``
            (use ``max_episode_steps``).
        InvalidDesignError: For a design outside the space (8 ints in 0-3, 3-6 legs).
    """
    from coopt_core.errors import ConfigError
    from coopt_core.gym_vector import NO_LIMIT

    if render_mode is not None:
        raise ConfigError(f"{ENV_ID} does not render; got render_mode={render_mode!r} (use None).")
    space, simulator, task = _components({"mode": mode}, task_params, NO_LIMIT, ENV_KEYWORDS)
    return simulator.make_env(space, _design(space, design), task, seed)


def make_vec_env(num_envs: int = 1, design: Any = None, designs: list[Any] | None = None, mode: str = "reduced",
                 seed: int | None = None, max_episode_steps: int | None = MAX_EPISODE_STEPS,
                 workers: int | None = None, executor: str | None = None, **task_params: Any) -> gym.vector.VectorEnv:
    """The ``soft_fem`` batch of ``designs`` (or ``num_envs`` copies of ``design``) as a gymnasium ``VectorEnv``.

    Actions are target pressures in kPa (0 to the simulator's ``p_max``), as for one env. ``workers``
    and ``executor`` are the simulator's (None: its defaults, one process).

    Raises:
        ConfigError: As :func:`make_env`, and for a bad ``num_envs`` / ``designs`` pair.
    """
    from coopt_core.gym_vector import DesignBatchVectorEnv, batch_designs, episode_limit

    values = batch_designs(ENV_ID, num_envs, design, designs)
    sim_params: dict[str, Any] = {"mode": mode}
    sim_params.update({k: v for k, v in (("workers", workers), ("executor", executor)) if v is not None})
    space, simulator, task = _components(sim_params, task_params, episode_limit(max_episode_steps), VECTOR_KEYWORDS)
    batch = simulator.make_batch(space, [_design(space, d) for d in values], task, seed)
    return DesignBatchVectorEnv(batch, action_low=0.0, action_high=simulator.p_max, seed=seed)


def register_envs() -> list[str]:
    """Register ``coopt/SoftCrawler-v0`` (idempotent); return the ids."""
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="coopt_soft_fem.gym_envs:make_env",
                 vector_entry_point="coopt_soft_fem.gym_envs:make_vec_env",
                 max_episode_steps=MAX_EPISODE_STEPS, disable_env_checker=False)
    return [ENV_ID]


register_envs()
