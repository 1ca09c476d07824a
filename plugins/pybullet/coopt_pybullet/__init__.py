"""coopt-pybullet plugin: the ``pybullet`` simulator for articulated robots."""
