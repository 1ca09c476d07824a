"""A MuJoCo shard stepped by ``mujoco.rollout``: MuJoCo's own thread pool steps all designs at once.

Designs are grouped by topology (models of one group share a size signature, as ``rollout``
requires); each control step is one ``rollout`` call per group with ``nstep = frame_skip``. States
live in arrays between calls, and the locomotion quantities come from the same sensors the loop
shard reads, so both shards report the same things. A reset of the data by MuJoCo's own
divergence guard (bad accelerations) sets the time back to 0, which marks the robot unstable.
"""

from __future__ import annotations

import mujoco
import numpy as np
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask, RobotState
from coopt_robot.terrain import Terrain
from mujoco import rollout

from coopt_mujoco.compile import topology
from coopt_mujoco.shard import MujocoShard

_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


class _Group:
    """Robots of one topology: their models, states and sensor values as arrays."""

    def __init__(self, shard: MujocoShard, idx: list[int], nthread: int) -> None:
        self.idx = np.asarray(idx, dtype=np.int64)
        cs = [shard.compiled[i] for i in idx]
        self.compiled = cs
        self.models = [c.model for c in cs]
        m0 = self.models[0]
        self.datas = [mujoco.MjData(m0) for _ in range(nthread)]
        self.nq, self.nv, self.nu = m0.nq, m0.nv, m0.nu
        self.state = np.zeros((len(idx), mujoco.mj_stateSize(m0, _SPEC)))
        self.sens = np.zeros((len(idx), m0.nsensordata))
        self.out_state: np.ndarray | None = None
        self.out_sens: np.ndarray | None = None
        self.ctrl = np.zeros((len(idx), 1, self.nu))
        c0 = cs[0]
        self.qadr = 1 + c0.qadr  # the state starts with the time
        self.dadr = 1 + self.nq + c0.dadr
        self.root_dadr = 1 + self.nq + c0.root_dadr
        self.planar = c0.robot.root_joint == "planar"
        self.fixed = c0.robot.root_joint == "fixed"
        self.link_sensors = c0.link_sensors
        self.quat_sensor = c0.quat_sensor
        self.touch = c0.touch_sensors
        self.touch_foot = c0.touch_foot


class MujocoRolloutShard(MujocoShard):
    """``k`` robots stepped together by ``mujoco.rollout`` with ``nthread`` threads.

    Args:
        nthread: Threads of MuJoCo's pool (None: the free cores).
        render_size: Renderer size (see :class:`MujocoShard`).
    """

    def __init__(self, nthread: int | None = None, render_size: tuple[int, int] = (320, 240)) -> None:
        super().__init__(render_size)
        if nthread is None:
            from coopt_robot.executor import free_cores

            nthread = free_cores()
        self.nthread = max(1, int(nthread))
        self._rollout = rollout.Rollout(nthread=self.nthread)
        self.groups: list[_Group] = []

    def build(self, robots: list[RobotDescription], terrain: Terrain, task: LocomotionTask) -> None:
        super().build(robots, terrain, task)
        by_topo: dict[tuple, list[int]] = {}
        for i, r in enumerate(robots):
            by_topo.setdefault(topology(r), []).append(i)
        self.groups = [_Group(self, idx, self.nthread) for idx in by_topo.values()]
        self._where = {}
        for g in self.groups:
            for row, i in enumerate(g.idx):
                self._where[int(i)] = (g, row)
        self._dt = task.timestep * task.frame_skip

    def set_state(self, i: int, root_pos: np.ndarray, q: np.ndarray) -> None:
        super().set_state(i, root_pos, q)
        g, row = self._where[i]
        c = self.compiled[i]
        mujoco.mj_getState(c.model, c.data, g.state[row], _SPEC)
        g.sens[row] = c.data.sensordata

    def step(self, actions: np.ndarray) -> None:
        fs = self.frame_skip
        for g in self.groups:
            if g.out_state is None or g.out_state.shape[1] != fs:
                g.out_state = np.zeros((len(g.idx), fs, g.state.shape[1]))
                g.out_sens = np.zeros((len(g.idx), fs, g.sens.shape[1]))
                g.ctrl = np.zeros((len(g.idx), fs, g.nu))
            g.ctrl[:] = actions[g.idx, None, : g.nu]
            t0 = g.state[:, 0].copy()
            # shapes and types are fixed above, so MuJoCo's argument checks can be skipped
            self._rollout.rollout(g.models, g.datas, g.state, g.ctrl, nstep=fs, state=g.out_state,
                                  sensordata=g.out_sens, skip_checks=True,
                                  control_spec=int(mujoco.mjtState.mjSTATE_CTRL))
            g.state[:] = g.out_state[:, -1]
            g.sens[:] = g.out_sens[:, -1]
            # MuJoCo's guard against diverged accelerations resets the data, time included
            self._bad[g.idx] = g.state[:, 0] < t0 + 0.5 * self._dt

    def read(self, out: RobotState) -> None:
        for g in self.groups:
            idx, s, sd = g.idx, g.state, g.sens
            ls = g.link_sensors
            out.torso_pos[idx] = sd[:, ls[0]]
            out.torso_quat[idx] = sd[:, g.quat_sensor : g.quat_sensor + 4]
            out.link_xy[idx] = sd[:, ls[:, :2]].mean(1)
            if g.fixed:
                out.torso_vel[idx] = 0.0
            elif g.planar:
                out.torso_vel[idx, 0] = s[:, g.root_dadr]
                out.torso_vel[idx, 1] = 0.0
                out.torso_vel[idx, 2] = s[:, g.root_dadr + 1]
            else:
                out.torso_vel[idx] = s[:, g.root_dadr : g.root_dadr + 3]
            n = g.qadr.size
            out.q[idx, :n] = s[:, g.qadr]
            out.qd[idx, :n] = s[:, g.dadr]
            if out.contact.shape[1]:
                out.contact[idx] = 0.0
                touch = sd[:, g.touch] > 0.0
                rows, cols = np.nonzero(touch)
                out.contact[idx[rows], g.touch_foot[cols]] = 1.0
        out.stable[:] = ~self._bad

    def _sync(self, i: int) -> None:
        g, row = self._where[i]
        c = self.compiled[i]
        mujoco.mj_setState(c.model, c.data, g.state[row], _SPEC)
        mujoco.mj_forward(c.model, c.data)

    def render(self, i: int, width: int, height: int) -> np.ndarray:
        self._sync(i)
        return super().render(i, width, height)

    def close(self) -> None:
        super().close()
        try:
            self._rollout.close()
        except Exception:  # noqa: BLE001 - best effort at shutdown
            pass
