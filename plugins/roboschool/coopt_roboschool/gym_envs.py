"""Gymnasium registration: ``coopt/{Hopper,Walker,Ant}-{mujoco,pybullet}-v0``.

Each id takes ``design=`` (a parameter vector or dict; default: the Roboschool robot) and the
locomotion task's keyword arguments, e.g.::

    import gymnasium as gym
    import coopt_roboschool  # registers the ids
    env = gym.make("coopt/Ant-mujoco-v0", design=my_params, terrain="incline")
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import register, registry

SPACES = {"Hopper": "hopper", "Walker": "walker", "Ant": "ant"}
SIMS = ("mujoco", "pybullet")


def make_env(space: str, sim: str, design: Any = None, seed: int | None = None, render_mode: str | None = None,
             width: int = 320, height: int = 240, **task_params: Any) -> gym.Env:
    """Build the env of one design (the entry point of every registered id).

    The space, the simulator and the task come from the plugin registry, so an id works where its
    simulator's plugin is installed (``pip install -e plugins/mujoco`` or ``plugins/pybullet``).

    Raises:
        UnknownComponentError: For a simulator that is not installed.
        ConfigError: For a render mode other than None or ``"rgb_array"``.
    """
    from coopt_core.errors import ConfigError
    from coopt_core.registry import get_registry

    if render_mode not in (None, "rgb_array"):
        raise ConfigError(f"coopt/{space}-{sim} envs render 'rgb_array' frames; got render_mode={render_mode!r}.")
    registry = get_registry()
    sp = registry.create("space", space)
    simulator = registry.create("sim", sim, {"width": width, "height": height})
    task = registry.create("task", "locomotion", task_params)
    if design is None:
        design = sp.default()
    elif isinstance(design, dict):
        design = sp.from_json(design)
    return simulator.make_env(sp, design, task, seed)


def register_envs() -> list[str]:
    """Register every id (idempotent); return them."""
    ids = []
    for label, space in SPACES.items():
        for sim in SIMS:
            env_id = f"coopt/{label}-{sim}-v0"
            if env_id not in registry:
                register(id=env_id, entry_point="coopt_roboschool.gym_envs:make_env",
                         kwargs={"space": space, "sim": sim}, max_episode_steps=None,
                         disable_env_checker=False)
            ids.append(env_id)
    return ids


register_envs()
