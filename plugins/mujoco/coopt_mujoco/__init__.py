"""coopt-mujoco plugin: the ``mujoco`` simulator for articulated robots."""

import coopt_robot  # noqa: F401  (chooses a headless GL backend before mujoco is imported)
