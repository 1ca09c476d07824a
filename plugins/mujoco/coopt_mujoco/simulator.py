"""The ``mujoco`` simulator."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import ClassVar

from coopt_robot.locomotion import RigidShard
from coopt_robot.simulator import RigidSimulator

from coopt_core.design_space import Design, DesignSpace
from coopt_core.executor import Executor, InlineExecutor
from coopt_core.threads import free_cores
from coopt_mujoco.rollout_shard import MujocoRolloutShard
from coopt_mujoco.shard import MujocoShard
from coopt_mujoco.still import save_still


class MujocoSimulator(RigidSimulator):
    """Articulated robots in MuJoCo: one model per design built through ``MjSpec`` (about a millisecond),
    frames from MuJoCo's offscreen renderer (``MUJOCO_GL=osmesa`` or ``egl`` when headless).

    Batches run with one of five executors, ``"rollout"``, ``"threads"`` and ``"inline"`` in this process:

    - ``"rollout"`` (default): designs grouped by topology into jobs of ``mujoco.rollout`` calls, each
      control step run by ``workers`` threads sharing the jobs (``rollout`` releases the GIL; a design
      alone in its job is stepped in place with ``mj_step``);
    - ``"threads"``: each design keeps its own ``MjData``, ``workers`` threads share ``mj_step`` calls
      (results identical to ``"inline"``);
    - ``"process"``: ``workers`` local processes, each stepping its share of designs;
    - ``"ray"``: ``workers`` Ray actors, on this machine or a cluster (see :mod:`coopt_core.ray_executor`);
    - ``"inline"``: one Python loop of ``mj_step`` calls.

    Args:
        workers: Threads, processes or actors of a batch (None: the free cores).
        executor: ``"rollout"``, ``"threads"``, ``"process"``, ``"ray"`` or ``"inline"``.
        width: Frame width.
        height: Frame height.
    """

    name = "mujoco"
    executors: ClassVar[tuple[str, ...]] = ("rollout", "threads", "process", "inline", "ray")

    def __init__(self, workers: int | None = None, executor: str = "rollout", width: int = 320,
                 height: int = 240) -> None:
        super().__init__(workers=workers, executor=executor, width=width, height=height)

    def _export(self, space: DesignSpace, design: Design, directory: Path) -> list[Path]:
        """MJCF and URDF (see :class:`RigidSimulator`) and ``robot.png``, a still in the spawn pose."""
        files = super()._export(space, design, directory)
        try:
            files.append(save_still(files[0].read_text(), directory / "robot.png"))
        except Exception as exc:  # noqa: BLE001 - no OpenGL context: the model files still count
            import warnings

            warnings.warn(f"mujoco: could not render {directory / 'robot.png'} ({type(exc).__name__}: {exc}); "
                          "set MUJOCO_GL=osmesa or egl", stacklevel=2)
        return files

    def batch_executor(self, n_designs: int) -> tuple[Executor, int]:
        if self.executor in ("threads", "rollout"):  # one shard, its own threads
            return InlineExecutor(), 1
        return super().batch_executor(n_designs)

    def shard_factory(self) -> Callable[[], RigidShard]:
        if self.executor in ("threads", "rollout"):
            threads = self.workers if self.workers is not None else free_cores()
            cls = MujocoShard if self.executor == "threads" else MujocoRolloutShard
            return functools.partial(cls, nthread=threads)
        return MujocoShard
