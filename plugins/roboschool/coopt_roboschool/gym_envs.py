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
from coopt_robot.locomotion import LocomotionTask
from gymnasium.envs.registration import register, registry

SPACES = {"Hopper": "hopper", "Walker": "walker", "Ant": "ant"}
SIMS = ("mujoco", "pybullet")


def make_env(space: str, sim: str, design: Any = None, seed: int | None = None, render_mode: str | None = None,
             width: int = 320, height: int = 240, **task_params: Any) -> gym.Env:
    """Build the env of one design (the entry point of every registered id)."""
    from coopt_roboschool.spaces import AntSpace, HopperSpace, WalkerSpace

    sp = {"hopper": HopperSpace, "walker": WalkerSpace, "ant": AntSpace}[space]()
    sp.name = space
    if sim == "mujoco":
        from coopt_mujoco.simulator import MujocoSimulator as Sim
    else:
        from coopt_pybullet.simulator import PybulletSimulator as Sim  # type: ignore[assignment]
    simulator = Sim(width=width, height=height)
    simulator.name = sim
    task = LocomotionTask(**task_params)
    task.name = "locomotion"
    if design is None:
        design = sp.default()
    elif isinstance(design, dict):
        design = sp.from_json(design)
    env = simulator._make_env(sp, sp.validate(design), task, seed, render_mode=render_mode)
    return env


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
