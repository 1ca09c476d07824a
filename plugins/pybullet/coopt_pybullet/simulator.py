"""The ``pybullet`` simulator."""

from __future__ import annotations

from collections.abc import Callable

from coopt_robot.locomotion import RigidShard
from coopt_robot.simulator import RigidSimulator


class PybulletSimulator(RigidSimulator):
    """Articulated robots in PyBullet: DIRECT mode, one client per env or batch worker (never
    reconnected per design), all robots of a worker in one world, frames from TinyRenderer.

    Args:
        workers: Worker processes of a batch (None: the free cores).
        executor: ``"process"`` or ``"inline"``.
        width: Frame width.
        height: Frame height.
    """

    name = "pybullet"

    def shard_factory(self) -> Callable[[], RigidShard]:
        from coopt_pybullet.shard import PybulletShard  # pybullet prints a banner on import: only when used

        return PybulletShard
