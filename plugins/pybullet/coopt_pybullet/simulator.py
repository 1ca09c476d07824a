"""The ``pybullet`` simulator."""

from __future__ import annotations

import functools
from collections.abc import Callable

from coopt_robot.locomotion import RigidShard
from coopt_robot.simulator import RigidSimulator


class PybulletSimulator(RigidSimulator):
    """Articulated robots in PyBullet: DIRECT mode, one client per env or batch worker (never
    reconnected per design), all robots of a worker in one world, frames from TinyRenderer.

    Joint damping, stiffness and armature follow MuJoCo's semantics (see ``coopt_pybullet.shard``);
    armature is rotor inertia added to the joint's link, exact for a joint whose parent does not rotate.

    Args:
        workers: Worker processes of a batch (None: the free cores).
        executor: ``"process"`` or ``"inline"``.
        width: Frame width.
        height: Frame height.
        armature: Model joint armature as rotor inertia added to the joint's link. Off by default:
            PyBullet's MJCF loader and the ``pybullet_envs`` Roboschool robots (the reference of the
            Roboschool spaces) ignore it, and on a floating robot the approximation also resists the
            whole body's rotation (the default Hopper's pitch inertia goes from 3.6 to 6.6 kg m^2),
            which MuJoCo's exact armature does not. Exact for a joint whose parent does not rotate.
    """

    name = "pybullet"

    def __init__(self, workers: int | None = None, executor: str = "process", width: int = 320,
                 height: int = 240, armature: bool = False) -> None:
        super().__init__(workers=workers, executor=executor, width=width, height=height)
        self.armature = bool(armature)

    def shard_factory(self) -> Callable[[], RigidShard]:
        from coopt_pybullet.shard import PybulletShard  # pybullet prints a banner on import: only when used

        return functools.partial(PybulletShard, armature=self.armature)
