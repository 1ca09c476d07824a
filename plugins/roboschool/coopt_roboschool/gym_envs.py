"""Gymnasium registration: ``coopt/{Hopper,Walker,Ant}-{mujoco,pybullet}-v0``.

Each id takes ``design=`` (a parameter vector or dict; default: the Roboschool robot) and the
locomotion task's keyword arguments, e.g.::

    import gymnasium as gym
    import coopt_roboschool  # registers the ids
    env = gym.make("coopt/Ant-mujoco-v0", design=my_params, terrain="incline")
    envs = gym.make_vec("coopt/Ant-mujoco-v0", vectorization_mode="vector_entry_point",
                        designs=[params_a, params_b], seed=0)

Episodes last ``max_episode_steps`` (the task's 1000 steps unless ``gym.make(..., max_episode_steps=N)``);
the vector entry point steps the simulator's own batch of the designs
(:class:`~coopt_core.gym_vector.DesignBatchVectorEnv`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from coopt_robot.locomotion import LocomotionTask
from gymnasium.envs.registration import register, registry

from coopt_core.gym_vector import parameter_default

SPACES = {"Hopper": "hopper", "Walker": "walker", "Ant": "ant"}
SIMS = ("mujoco", "pybullet")
TASK = "locomotion"
MAX_EPISODE_STEPS: int = parameter_default(LocomotionTask, "max_steps")
"""The registered ``max_episode_steps``: the locomotion task's episode length."""

ENV_KEYWORDS = ("design", "seed", "render_mode", "width", "height")
VECTOR_KEYWORDS = ("num_envs", "design", "designs", "seed", "max_episode_steps", "render_mode", "width", "height",
                   "workers", "executor")
REFUSED = {"max_steps": "the episode length of a gymnasium id is gymnasium's max_episode_steps, "
                        "e.g. gym.make(id, max_episode_steps=500)."}


def _components(env_id: str, space: str, sim: str, sim_params: dict[str, Any], task_params: dict[str, Any],
                max_steps: int, own: tuple[str, ...]) -> tuple[Any, Any, Any]:
    from coopt_core.gym_vector import check_keywords, named_parameters
    from coopt_core.registry import get_registry

    reg = get_registry()
    check_keywords(env_id, task_params, own, TASK, named_parameters(reg.get("task", TASK).factory), REFUSED)
    sp = reg.create("space", space)
    simulator = reg.create("sim", sim, sim_params)
    task = reg.create("task", TASK, {**task_params, "max_steps": max_steps})
    return sp, simulator, task


def _design(env_id: str, sp: Any, design: Any) -> Any:
    if design is None:
        return sp.default()
    if isinstance(design, dict):
        return sp.from_json(design)
    return design


def make_env(space: str, sim: str, design: Any = None, seed: int | None = None, render_mode: str | None = None,
             width: int = 320, height: int = 240, **task_params: Any) -> gym.Env:
    """Build the env of one design (the entry point of every registered id).

    The space, the simulator and the task come from the plugin registry, so an id works where its
    simulator's plugin is installed (``pip install -e plugins/mujoco`` or ``plugins/pybullet``). The
    task has no step limit of its own: gymnasium's ``TimeLimit`` (``max_episode_steps``) ends episodes.

    Raises:
        UnknownComponentError: For a simulator that is not installed.
        ConfigError: For a render mode other than None or ``"rgb_array"``, a keyword that neither the
            env nor the task takes ("Did you mean ...?"), ``max_steps`` (use ``max_episode_steps``),
            or a design dict with an unknown key.
    """
    from coopt_core.errors import ConfigError
    from coopt_core.gym_vector import NO_LIMIT

    env_id = f"coopt/{_label(space)}-{sim}-v0"
    if render_mode not in (None, "rgb_array"):
        raise ConfigError(f"{env_id} renders 'rgb_array' frames; got render_mode={render_mode!r}.")
    sp, simulator, task = _components(env_id, space, sim, {"width": width, "height": height}, task_params,
                                      NO_LIMIT, ENV_KEYWORDS)
    return simulator.make_env(sp, _design(env_id, sp, design), task, seed)


def make_vec_env(space: str, sim: str, num_envs: int = 1, design: Any = None, designs: list[Any] | None = None,
                 seed: int | None = None, max_episode_steps: int | None = MAX_EPISODE_STEPS,
                 render_mode: str | None = None, width: int = 320, height: int = 240, workers: int | None = None,
                 executor: str | None = None, **task_params: Any) -> gym.vector.VectorEnv:
    """Build the simulator's batch of ``designs`` (or ``num_envs`` copies of ``design``) as a gymnasium ``VectorEnv``.

    The vector entry point of every registered id. Design ``i`` resets from seed ``seed + 7919 i``
    (``coopt_robot.batch.RESET_SEED_STRIDE``), as a single env reset with that seed does.

    Args:
        space: Registered design space.
        sim: Registered simulator.
        num_envs: Number of sub-envs (with ``designs``: 1 or ``len(designs)``).
        design: The design of every sub-env (default: the space's default).
        designs: One design per sub-env.
        seed: Seed of the batch.
        max_episode_steps: Episode length (None or -1: no limit).
        render_mode: None or ``"rgb_array"``.
        width: Frame width.
        height: Frame height.
        workers: The simulator's ``workers`` (shards of the batch; None: its default).
        executor: The simulator's ``executor`` (None: its default).
        **task_params: Parameters of the locomotion task.

    Raises:
        ConfigError: As :func:`make_env`, and for a bad ``num_envs`` / ``designs`` pair.
    """
    from coopt_core.gym_vector import DesignBatchVectorEnv, batch_designs, episode_limit

    env_id = f"coopt/{_label(space)}-{sim}-v0"
    values = batch_designs(env_id, num_envs, design, designs)
    sim_params: dict[str, Any] = {"width": width, "height": height}
    sim_params.update({k: v for k, v in (("workers", workers), ("executor", executor)) if v is not None})
    sp, simulator, task = _components(env_id, space, sim, sim_params, task_params, episode_limit(max_episode_steps),
                                      VECTOR_KEYWORDS)
    batch = simulator.make_batch(sp, [_design(env_id, sp, d) for d in values], task, seed)
    return DesignBatchVectorEnv(batch, seed=seed, render_mode=render_mode, width=width, height=height)


def _label(space: str) -> str:
    return {v: k for k, v in SPACES.items()}.get(space, space)


def register_envs() -> list[str]:
    """Register every id (idempotent); return them."""
    ids = []
    for label, space in SPACES.items():
        for sim in SIMS:
            env_id = f"coopt/{label}-{sim}-v0"
            if env_id not in registry:
                register(id=env_id, entry_point="coopt_roboschool.gym_envs:make_env",
                         vector_entry_point="coopt_roboschool.gym_envs:make_vec_env",
                         kwargs={"space": space, "sim": sim}, max_episode_steps=MAX_EPISODE_STEPS,
                         disable_env_checker=False)
            ids.append(env_id)
    return ids


register_envs()
