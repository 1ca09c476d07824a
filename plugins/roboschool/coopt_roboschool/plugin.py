"""coopt plugin entry point: design spaces ``hopper``, ``walker``, ``ant`` and the task ``locomotion``."""

from __future__ import annotations

from coopt_core.hookspecs import Register, hookimpl

DEFAULTS = {"sim": "mujoco", "algorithm": "coopt", "trainer": "ppo", "distribution": "gmm", "task": "locomotion"}
# A smaller KL target than the trainer's 0.02: 2812 / 2202 / 2224 vs 2218 / 2246 / 2257 on the Hopper at 1M steps
# (docs/rl_results.md); not measured on the Walker and the Ant, which keep the trainer default.
HOPPER_DEFAULTS = {**DEFAULTS, "trainer.target_kl": "0.01"}


@hookimpl
def register_design_spaces(register: Register) -> None:
    from coopt_roboschool.spaces import AntSpace, HopperSpace, WalkerSpace

    register(HopperSpace, name="hopper", defaults=HOPPER_DEFAULTS,
             description="Roboschool Hopper, 8 link lengths/radii in 0.5x-1.5x the default (chapter 3).")
    register(WalkerSpace, name="walker", defaults=DEFAULTS,
             description="Roboschool Walker2D, 8 link lengths/radii shared by both legs (chapter 3).")
    register(AntSpace, name="ant", defaults=DEFAULTS,
             description="Roboschool Ant, torso radius + 24 leg lengths/radii (chapter 3).")


@hookimpl
def register_tasks(register: Register) -> None:
    from coopt_robot.locomotion import LocomotionTask

    register(LocomotionTask, name="locomotion",
             description="Walk forward on level, 5-degree inclined or height-field ground (Roboschool reward).")


@hookimpl
def register_config_dirs() -> list[str]:
    return ["pkg://coopt_roboschool.conf"]
