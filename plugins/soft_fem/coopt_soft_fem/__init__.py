"""coopt-soft-fem: the soft crawler of chapter 5 on our own reduced-order FEM.

Importing the package registers the gymnasium id ``coopt/SoftCrawler-v0``.
"""

from coopt_soft_fem import gym_envs as _gym_envs  # noqa: F401  (registers the id)
