"""coopt-mjwarp plugin: the ``mjwarp`` simulator, many articulated robots in batched MuJoCo Warp models."""

import coopt_robot  # noqa: F401  (chooses a headless GL backend before mujoco is imported)
