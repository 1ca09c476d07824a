"""coopt-roboschool: Roboschool Hopper, Walker and Ant design spaces and the locomotion task.

Importing the package registers the gymnasium ids ``coopt/{Hopper,Walker,Ant}-{mujoco,pybullet}-v0``.
"""

from coopt_roboschool import gym_envs as _gym_envs  # noqa: F401  (registers the ids)
