"""The MuJoCo engine part of the locomotion runner: k independent models stepped in one process."""

from __future__ import annotations

import mujoco
import numpy as np
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask, RigidShard, RobotState
from coopt_robot.mjcf import PhysicsOptions
from coopt_robot.terrain import Terrain

from coopt_mujoco.compile import CompiledRobot, compile_robot

_BAD_WARNINGS = [int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQPOS),
                 int(mujoco.mjtWarning.mjWARN_BADQVEL)]


def read_sensors(c: CompiledRobot, sd: np.ndarray, i: int, torso_pos: np.ndarray, torso_quat: np.ndarray,
                 link_xy: np.ndarray, contact: np.ndarray) -> None:
    """Fill robot ``i``'s torso pose, mean link position and foot contacts from its sensor data."""
    ls = c.link_sensors
    torso_pos[i] = sd[ls[0]]
    q = c.quat_sensor
    torso_quat[i] = sd[q : q + 4]
    link_xy[i] = sd[ls[:, :2]].mean(0)
    if contact.shape[1]:
        contact[i] = 0.0
        touch = sd[c.touch_sensors] > 0.0
        contact[i, c.touch_foot[touch]] = 1.0


class MujocoShard(RigidShard):
    """``k`` robots, one ``MjModel``/``MjData`` each (designs may differ arbitrarily).

    Args:
        render_size: ``(width, height)`` of the offscreen renderer created on the first ``render``.
    """

    def __init__(self, render_size: tuple[int, int] = (320, 240)) -> None:
        self.robots: list[RobotDescription] = []
        self.compiled: list[CompiledRobot] = []
        self.frame_skip = 4
        self._renderers: dict[tuple[int, int, int], mujoco.Renderer] = {}
        self._render_size = render_size

    def build(self, robots: list[RobotDescription], terrain: Terrain, task: LocomotionTask) -> None:
        opts = PhysicsOptions(timestep=task.timestep)
        self.frame_skip = task.frame_skip
        self.robots = list(robots)
        self.compiled = [compile_robot(r, terrain, opts) for r in robots]
        for key in list(self._renderers):
            self._renderers.pop(key).close()
        self._warn = np.zeros(len(robots), dtype=np.int64)
        self._bad = np.zeros(len(robots), dtype=bool)
        # per robot: weights averaging the link frames, contiguous joint slices where possible
        self._weights = []
        self._qslice = []
        self._views = []
        for c in self.compiled:
            w = np.zeros(c.model.nbody)
            w[c.link_bodies] = 1.0 / len(c.link_bodies)
            self._weights.append(w)
            contiguous = c.qadr.size and np.all(np.diff(c.qadr) == 1) and np.all(np.diff(c.dadr) == 1)
            self._qslice.append(
                (slice(int(c.qadr[0]), int(c.qadr[-1]) + 1), slice(int(c.dadr[0]), int(c.dadr[-1]) + 1))
                if contiguous else (c.qadr, c.dadr)
            )
            d = c.data
            # numpy views into MjData stay valid for its lifetime: build them once
            root_vel = d.qvel[c.root_dadr : c.root_dadr + 3] if c.root_dadr >= 0 else np.zeros(3)
            qs, ds = self._qslice[-1]
            self._views.append((d.xpos, d.xpos[c.torso], d.xquat[c.torso], root_vel,
                                d.qpos[qs] if isinstance(qs, slice) else None,
                                d.qvel[ds] if isinstance(ds, slice) else None, d.ctrl, d.warning.number))

    @staticmethod
    def _warnings(c: CompiledRobot) -> int:
        w = c.data.warning.number
        return int(w[_BAD_WARNINGS[0]] + w[_BAD_WARNINGS[1]] + w[_BAD_WARNINGS[2]])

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
        self._warn[i] = self._warnings(c)
        self._bad[i] = False

    def step(self, actions: np.ndarray) -> None:
        fs = self.frame_skip
        b0, b1, b2 = _BAD_WARNINGS
        for i, c in enumerate(self.compiled):
            v = self._views[i]
            ctrl = v[6]
            ctrl[:] = actions[i, : ctrl.shape[0]]
            mujoco.mj_step(c.model, c.data, fs)
            wn = v[7]
            w = int(wn[b0] + wn[b1] + wn[b2])
            self._bad[i] = w != self._warn[i]
            self._warn[i] = w

    def read(self, out: RobotState) -> None:
        tp, tq, tv, lxy, oq, oqd, oc = (out.torso_pos, out.torso_quat, out.torso_vel, out.link_xy, out.q, out.qd,
                                        out.contact)
        for i, c in enumerate(self.compiled):
            d = c.data
            sd = d.sensordata
            read_sensors(c, sd, i, tp, tq, lxy, oc)
            _, _, _, root_vel, qpos, qvel = self._views[i][:6]
            if c.robot.root_joint == "planar":
                tv[i] = (root_vel[0], 0.0, root_vel[1])
            else:
                tv[i] = root_vel
            n = c.qadr.size
            if qpos is not None:
                oq[i, :n] = qpos
                oqd[i, :n] = qvel
            else:
                oq[i, :n] = d.qpos[c.qadr]
                oqd[i, :n] = d.qvel[c.dadr]
        out.stable[:] = ~self._bad

    def render(self, i: int, width: int, height: int) -> np.ndarray:
        c = self.compiled[i]
        key = (i, width, height)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(c.model, height=height, width=width)
        renderer = self._renderers[key]
        cam = mujoco.MjvCamera()
        cam.lookat[:] = c.data.xpos[c.torso]
        cam.distance = 2.5 + 2.0 * float(np.ptp(c.data.xpos[c.link_bodies], axis=0).max())
        cam.azimuth = 90.0
        cam.elevation = -15.0
        renderer.update_scene(c.data, camera=cam)
        return renderer.render().copy()

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()
