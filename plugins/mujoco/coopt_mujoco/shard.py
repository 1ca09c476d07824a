"""The MuJoCo engine part of the locomotion runner: k independent models stepped in one process.

Every robot keeps its own ``MjData`` for its whole life (no state is copied in or out of MuJoCo
between control steps, so solver warm starts carry over). A control step is one ``mj_step(m, d,
frame_skip)`` per robot; MuJoCo releases the GIL inside it, so with ``nthread > 1`` a few Python
threads step disjoint robots in parallel (this thread is one of them). After stepping, each robot's
state and sensor values are copied into one flat buffer (:mod:`coopt_mujoco.layout`), from which
the whole shard is read with a few vectorised numpy calls.

Snapshots (:meth:`~coopt_robot.locomotion.RigidShard.snapshot_robot`): a robot's snapshot is its ``MjData``'s
integration state (``mjSTATE_INTEGRATION``: time, positions, velocities, actuator and plugin
states, controls, applied forces, solver warm start and the rest that ``mj_step`` reads), its slots
of the flat buffer and its warning counters, so a restored robot steps on bit for bit.
"""

from __future__ import annotations

import re
from concurrent.futures import ThreadPoolExecutor
from typing import Any, ClassVar

import mujoco
import numpy as np
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask, RigidShard, RobotState
from coopt_robot.mjcf import PhysicsOptions
from coopt_robot.terrain import Terrain

from coopt_core.batch import restore_array, snapshot_part
from coopt_core.loggers import report_engine_warning
from coopt_mujoco.compile import CompiledRobot, compile_robot
from coopt_mujoco.layout import STATE_SPEC, StateLayout
from coopt_mujoco.render import RobotRenderers

_BAD_WARNINGS = [int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQPOS),
                 int(mujoco.mjtWarning.mjWARN_BADQVEL)]
_DETAILS = re.compile(r" at |\. ")
"""Where a MuJoCo warning's details (the DOF, the time) start: "Nan, Inf or huge value in QACC at DOF 3. ..."."""
_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)
"""The state a snapshot keeps of a robot's ``MjData``: all that ``mj_step`` reads."""


def _on_mujoco_warning(text: str) -> None:
    """MuJoCo's warning handler (``mju_user_warning``): instead of a line printed from C for every episode
    that diverges, one counted line per kind and iteration, the texts in the run's ``coopt.log``."""
    report_engine_warning("MuJoCo", _DETAILS.split(text, maxsplit=1)[0].rstrip("."), text)


class MujocoShard(RigidShard):
    """``k`` robots, one ``MjModel``/``MjData`` each (designs may differ arbitrarily).

    Args:
        nthread: Threads stepping the robots (this one included); 1 steps them in a plain loop.
        render_size: ``(width, height)`` of the offscreen renderer created on the first ``render``.
    """

    engine: ClassVar[str] = "mujoco"

    def __init__(self, nthread: int = 1, render_size: tuple[int, int] = (320, 240)) -> None:
        self.nthread = max(1, int(nthread))
        self.robots: list[RobotDescription] = []
        self.compiled: list[CompiledRobot] = []
        self.frame_skip = 4
        self._renderers = RobotRenderers()
        self._render_size = render_size
        self._pool: ThreadPoolExecutor | None = None

    # -- building ------------------------------------------------------------------------------
    def build(self, robots: list[RobotDescription], terrain: Terrain, task: LocomotionTask) -> None:
        mujoco.set_mju_user_warning(_on_mujoco_warning)  # in the process that steps the robots
        opts = PhysicsOptions(timestep=task.timestep)
        self.frame_skip = task.frame_skip
        self._timestep = task.timestep
        self.robots = list(robots)
        self.compiled = [compile_robot(r, terrain, opts) for r in robots]
        self._renderers.close()
        k = len(robots)
        n_joints = max((r.num_actuators for r in robots), default=0)
        n_feet = max((len(r.feet) for r in robots), default=0)
        self.layout = self._make_layout(n_joints, n_feet)
        self._actions = np.zeros((k, max((c.model.nu for c in self.compiled), default=0)))
        self._warnings = np.zeros((k, int(mujoco.mjtWarning.mjNWARNING)), dtype=np.int32)
        self._warn_sum = np.zeros(k, dtype=np.int64)
        self._bad = np.zeros(k, dtype=bool)
        # per robot, everything the stepping loop touches, built once (numpy views into MjData
        # stay valid for its lifetime)
        self._slots = []
        for i, c in enumerate(self.compiled):
            d = c.data
            self._slots.append((c.model, d, d.ctrl, self._actions[i, : c.model.nu], self.layout.state_view(i),
                                self.layout.sens_view(i), d.sensordata, d.warning.number, self._warnings[i]))
        # the most expensive robots first, so that the threads finish together
        cost = [c.model.nv + 2 * c.model.ngeom for c in self.compiled]
        self._order = [int(i) for i in np.argsort(cost, kind="stable")[::-1]]
        if self.nthread > 1 and k > 1 and self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=self.nthread - 1, thread_name_prefix="coopt-mujoco")

    def _make_layout(self, n_joints: int, n_feet: int) -> StateLayout:
        return StateLayout(self.compiled, n_joints, n_feet)

    # -- stepping ------------------------------------------------------------------------------
    def set_state(self, i: int, root_pos: np.ndarray, q: np.ndarray) -> None:
        c = self.compiled[i]
        m, d = c.model, c.data
        mujoco.mj_resetData(m, d)
        r = c.robot
        if r.root_joint == "free":
            d.qpos[c.root_qadr : c.root_qadr + 3] = root_pos
            d.qpos[c.root_qadr + 3 : c.root_qadr + 7] = r.spawn_quat
        elif r.root_joint == "planar":
            d.qpos[c.root_qadr] = root_pos[0] - r.spawn_pos[0]
            d.qpos[c.root_qadr + 1] = root_pos[2] - r.spawn_pos[2]
        d.qpos[c.qadr] = q
        mujoco.mj_forward(m, d)
        self._capture(i)
        self._warn_sum[i] = self._warnings[i, _BAD_WARNINGS].sum()
        self._bad[i] = False

    def _capture(self, i: int) -> None:
        m, d, _, _, state, sens_out, sens, warn, warn_out = self._slots[i]
        mujoco.mj_getState(m, d, state, STATE_SPEC)
        sens_out[:] = sens
        warn_out[:] = warn

    def _run(self, todo: Any) -> None:
        """Step robots taken from the shared iterator ``todo`` until it is exhausted."""
        fs = self.frame_skip
        step, get_state = mujoco.mj_step, mujoco.mj_getState
        slots = self._slots
        for i in todo:  # next() on a list iterator is atomic: threads never take the same robot
            m, d, ctrl, action, state, sens_out, sens, warn, warn_out = slots[i]
            ctrl[:] = action
            step(m, d, fs)  # releases the GIL
            get_state(m, d, state, STATE_SPEC)
            sens_out[:] = sens
            warn_out[:] = warn

    def step(self, actions: np.ndarray) -> None:
        a = self._actions
        a[:] = actions[:, : a.shape[1]]
        t0 = self.layout.time.copy()
        todo = iter(self._order)
        if self._pool is not None:
            futures = [self._pool.submit(self._run, todo) for _ in range(self.nthread - 1)]
            self._run(todo)
            for f in futures:
                f.result()
        else:
            self._run(todo)
        w = self._warnings
        warn_sum = w[:, _BAD_WARNINGS[0]] + w[:, _BAD_WARNINGS[1]] + w[:, _BAD_WARNINGS[2]]
        # MuJoCo resets diverged data (time back to 0) and counts a warning
        self._bad = (warn_sum != self._warn_sum) | (self.layout.time < t0 + (self.frame_skip - 0.5) * self._timestep)
        self._warn_sum = warn_sum

    def read(self, out: RobotState) -> None:
        self.layout.read(out)
        np.logical_not(self._bad, out=out.stable)

    # -- snapshots -----------------------------------------------------------------------------
    def snapshot_robot(self, i: int) -> dict[str, Any]:
        m, d = self.compiled[i].model, self.compiled[i].data
        integration = np.empty(mujoco.mj_stateSize(m, _INTEGRATION))
        mujoco.mj_getState(m, d, integration, _INTEGRATION)
        return {"data": integration, "state": self.layout.state_view(i).copy(),
                "sensors": self.layout.sens_view(i).copy(), "warning_number": d.warning.number.copy(),
                "warning_lastinfo": d.warning.lastinfo.copy(), "warnings": self._warnings[i].copy(),
                "warn_sum": self._warn_sum[i : i + 1].copy(), "bad": self._bad[i : i + 1].copy()}

    def restore_robot(self, i: int, state: dict[str, Any]) -> None:
        m, d = self.compiled[i].model, self.compiled[i].data
        what = f"MuJoCo robot {i} of the shard"

        def put(target: np.ndarray, key: str) -> None:
            restore_array(target, snapshot_part(state, key, np.ndarray, what), what)

        integration = np.empty(mujoco.mj_stateSize(m, _INTEGRATION))
        put(integration, "data")
        mujoco.mj_setState(m, d, integration, _INTEGRATION)
        mujoco.mj_forward(m, d)  # positions of bodies for rendering; the state is what was saved
        mujoco.mj_setState(m, d, integration, _INTEGRATION)
        put(self.layout.state_view(i), "state")
        put(self.layout.sens_view(i), "sensors")
        put(d.warning.number, "warning_number")
        put(d.warning.lastinfo, "warning_lastinfo")
        put(self._warnings[i], "warnings")
        put(self._warn_sum[i : i + 1], "warn_sum")
        put(self._bad[i : i + 1], "bad")

    # -- rendering -----------------------------------------------------------------------------
    def render(self, i: int, width: int, height: int) -> np.ndarray:
        return self._renderers.render(i, self.compiled[i], width, height)

    def close(self) -> None:
        self._renderers.close()
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
