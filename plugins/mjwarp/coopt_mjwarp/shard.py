"""The MuJoCo Warp engine part of the locomotion task: robots grouped into batched models on one device.

A :class:`MjwarpShard` is a :class:`~coopt_robot.locomotion.RigidShard`: the CPU
:class:`~coopt_robot.locomotion.LocomotionRunner` can drive it (single environments), and
:class:`~coopt_mjwarp.locomotion.DeviceLocomotion` drives it without leaving the device (batches).
After every step it gathers what the task reads (torso pose and velocity, link positions, actuated
joints, foot contacts) from each group's MuJoCo Warp arrays into one set of device tensors,
:attr:`MjwarpShard.state`, from the same sensors the ``mujoco`` simulator reads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
import torch
from coopt_mujoco.compile import CompiledRobot, compile_robot
from coopt_mujoco.render import RobotRenderers
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask, RigidShard, RobotState
from coopt_robot.mjcf import PhysicsOptions
from coopt_robot.terrain import Terrain

from coopt_core.batch import snapshot_part
from coopt_mjwarp.device import restore_tensor, tensor_snapshot, torch_device, view, warp_device
from coopt_mjwarp.worlds import WorldGroup, structure_key


@dataclass
class DeviceState:
    """:class:`~coopt_robot.locomotion.RobotState` as float64 device tensors (same fields and padding)."""

    torso_pos: torch.Tensor
    torso_quat: torch.Tensor
    torso_vel: torch.Tensor
    link_xy: torch.Tensor
    q: torch.Tensor
    qd: torch.Tensor
    contact: torch.Tensor
    stable: torch.Tensor

    @staticmethod
    def zeros(k: int, n_joints: int, n_feet: int, device: torch.device) -> DeviceState:
        """State of ``k`` robots at the origin."""
        def z(*shape: int) -> torch.Tensor:
            return torch.zeros(shape, dtype=torch.float64, device=device)

        quat = z(k, 4)
        quat[:, 0] = 1.0
        return DeviceState(z(k, 3), quat, z(k, 3), z(k, 2), z(k, n_joints), z(k, n_joints), z(k, n_feet),
                           torch.ones(k, dtype=torch.bool, device=device))


class _Gather:
    """Column indices of one group's sensors and state that fill its rows of a :class:`DeviceState`."""

    def __init__(self, c: CompiledRobot, device: torch.device) -> None:
        def t(a: Any) -> torch.Tensor:
            return torch.as_tensor(np.asarray(a, dtype=np.int64), device=device)

        self.torso_pos = t(c.link_sensors[0])
        self.torso_quat = t(c.quat_sensor + np.arange(4))
        self.links = t(c.link_sensors[:, :2])
        self.root = c.robot.root_joint
        self.root_dadr = int(c.root_dadr)
        self.qadr, self.dadr = t(c.qadr), t(c.dadr)
        self.touch, self.touch_foot = t(c.touch_sensors), t(c.touch_foot)
        self.n_act = int(c.qadr.size)


SNAPSHOT_FIELDS = ("time", "qpos", "qvel", "act", "qacc_warmstart", "ctrl", "sensordata")
"""The fields of a world's MuJoCo Warp data that its next steps and reads depend on (MuJoCo's
integration state, less the applied forces and mocap bodies, which coopt's scenes leave at zero)."""


class MjwarpShard(RigidShard):
    """``k`` robots in batched MuJoCo Warp models, one per structure (see :mod:`coopt_mjwarp.worlds`).

    Args:
        device: Warp device name (``"cpu"``, ``"cuda"``, ``"cuda:N"``).
        render_size: Unused; frames have the size each :meth:`render` call asks for.
    """

    def __init__(self, device: str = "cpu", render_size: tuple[int, int] = (320, 240)) -> None:
        self.device_name = device
        self.robots: list[RobotDescription] = []
        self.groups: list[WorldGroup] = []
        self._renderers = RobotRenderers()

    # -- building ------------------------------------------------------------------------------
    def build(self, robots: list[RobotDescription], terrain: Terrain, task: LocomotionTask) -> None:
        self.wp_device = warp_device(self.device_name)
        self.device = torch_device(self.wp_device)
        opts = PhysicsOptions(timestep=task.timestep)
        self.robots = list(robots)
        self.compiled = [compile_robot(r, terrain, opts) for r in robots]
        by_key: dict[str, list[int]] = {}
        for i, c in enumerate(self.compiled):
            by_key.setdefault(structure_key(c.model), []).append(i)
        self.groups = [WorldGroup([self.compiled[i] for i in rows], rows, self.wp_device, task.frame_skip)
                       for rows in by_key.values()]
        self._rows = [torch.as_tensor(g.rows, dtype=torch.long, device=self.device) for g in self.groups]
        self._gathers = [_Gather(g.index, self.device) for g in self.groups]
        k = len(robots)
        self.n_joints = max((r.num_actuators for r in robots), default=0)
        self.n_feet = max((len(r.feet) for r in robots), default=0)
        self.state = DeviceState.zeros(k, self.n_joints, self.n_feet, self.device)
        self._group_of = np.zeros(k, dtype=np.int64)
        self._local = np.zeros(k, dtype=np.int64)
        for gi, g in enumerate(self.groups):
            self._group_of[g.rows] = gi
            self._local[g.rows] = np.arange(g.nworld)
        self._renderers.close()
        self.gather()

    # -- resetting -----------------------------------------------------------------------------
    def set_state(self, i: int, root_pos: np.ndarray, q: np.ndarray) -> None:
        self.set_states(np.array([i]), np.asarray(root_pos, dtype=np.float64)[None],
                        np.asarray(q, dtype=np.float64)[None])

    def set_states(self, indices: np.ndarray, root_pos: np.ndarray, q: np.ndarray) -> None:
        """Put robots ``indices`` at rest at ``root_pos`` ``(m, 3)`` with actuated joints at ``q`` ``(m, >= J_i)``.

        The state is written on the device, one reset per group; the other robots are untouched.
        """
        indices = np.asarray(indices, dtype=np.int64)
        for gi in np.unique(self._group_of[indices]):
            g = self.groups[int(gi)]
            sel = np.flatnonzero(self._group_of[indices] == gi)
            local = self._local[indices[sel]]
            c = g.index
            robots = [self.robots[int(i)] for i in indices[sel]]
            qpos = g.qpos0[torch.as_tensor(local, device=self.device)].clone().to(torch.float64)
            pos = torch.as_tensor(root_pos[sel], dtype=torch.float64, device=self.device)
            if c.robot.root_joint == "free":
                qpos[:, c.root_qadr : c.root_qadr + 3] = pos
                qpos[:, c.root_qadr + 3 : c.root_qadr + 7] = torch.as_tensor(
                    np.array([r.spawn_quat for r in robots]), dtype=torch.float64, device=self.device)
            elif c.robot.root_joint == "planar":
                spawn = torch.as_tensor(np.array([r.spawn_pos for r in robots]), dtype=torch.float64,
                                        device=self.device)
                qpos[:, c.root_qadr] = pos[:, 0] - spawn[:, 0]
                qpos[:, c.root_qadr + 1] = pos[:, 2] - spawn[:, 2]
            n = c.qadr.size
            qpos[:, torch.as_tensor(c.qadr, device=self.device)] = torch.as_tensor(
                q[sel, :n], dtype=torch.float64, device=self.device)
            g.reset(torch.as_tensor(local, device=self.device), qpos)
        self.gather()
        self.state.stable[torch.as_tensor(indices, device=self.device)] = True

    # -- stepping ------------------------------------------------------------------------------
    def step(self, actions: np.ndarray | torch.Tensor) -> None:
        a = torch.as_tensor(actions, device=self.device)
        for g, rows in zip(self.groups, self._rows):
            nu = g.ctrl.shape[1]
            g.ctrl.copy_(a[rows, :nu])
            g.step()
        self.gather()

    def gather(self) -> None:
        """Fill :attr:`state` from every group's arrays (device to device)."""
        st = self.state
        for g, rows, ix in zip(self.groups, self._rows, self._gathers):
            sens, qpos, qvel = g.sens.double(), g.qpos.double(), g.qvel.double()
            st.torso_pos[rows] = sens[:, ix.torso_pos]
            st.torso_quat[rows] = sens[:, ix.torso_quat]
            st.link_xy[rows] = sens[:, ix.links].mean(1)
            vel = torch.zeros(len(rows), 3, dtype=torch.float64, device=self.device)
            if ix.root == "free":
                vel = qvel[:, ix.root_dadr : ix.root_dadr + 3]
            elif ix.root == "planar":  # (x, z) slides: no sideways velocity
                vel[:, 0], vel[:, 2] = qvel[:, ix.root_dadr], qvel[:, ix.root_dadr + 1]
            st.torso_vel[rows] = vel
            if ix.n_act:
                st.q[rows, : ix.n_act] = qpos[:, ix.qadr]
                st.qd[rows, : ix.n_act] = qvel[:, ix.dadr]
            if self.n_feet:
                contact = torch.zeros(len(rows), self.n_feet, dtype=torch.float64, device=self.device)
                if len(ix.touch):
                    touched = (sens[:, ix.touch] > 0.0).double()
                    contact.scatter_reduce_(1, ix.touch_foot.expand(len(rows), -1), touched, "amax")
                st.contact[rows] = contact
            st.stable[rows] = torch.isfinite(qpos).all(1) & torch.isfinite(qvel).all(1)

    def read(self, out: RobotState) -> None:
        st = self.state
        out.torso_pos[:] = st.torso_pos.cpu().numpy()
        out.torso_quat[:] = st.torso_quat.cpu().numpy()
        out.torso_vel[:] = st.torso_vel.cpu().numpy()
        out.link_xy[:] = st.link_xy.cpu().numpy()
        out.q[:] = st.q.cpu().numpy()
        out.qd[:] = st.qd.cpu().numpy()
        out.contact[:] = st.contact.cpu().numpy()
        out.stable[:] = st.stable.cpu().numpy()

    # -- snapshots -----------------------------------------------------------------------------
    def _world(self, i: int) -> tuple[WorldGroup, slice]:
        w = int(self._local[i])
        return self.groups[int(self._group_of[i])], slice(w, w + 1)

    def snapshot_robot(self, i: int) -> dict[str, Any]:
        g, w = self._world(i)
        return {name: tensor_snapshot(view(getattr(g.data, name))[w]) for name in SNAPSHOT_FIELDS}

    def restore_robot(self, i: int, state: dict[str, Any]) -> None:
        g, w = self._world(i)
        what = f"MuJoCo Warp robot {i} of the shard"
        for name in SNAPSHOT_FIELDS:  # torch writes; the group's next Warp step waits for them
            restore_tensor(view(getattr(g.data, name))[w], snapshot_part(state, name, np.ndarray, what), what)
        self.gather()

    # -- rendering -----------------------------------------------------------------------------
    def render(self, i: int, width: int, height: int) -> np.ndarray:
        """A frame of robot ``i`` from MuJoCo's renderer, its world's state copied into its ``MjData``."""
        g = self.groups[int(self._group_of[i])]
        w = int(self._local[i])
        c = self.compiled[i]
        c.data.qpos[:] = g.qpos[w].cpu().numpy()
        c.data.qvel[:] = g.qvel[w].cpu().numpy()
        mujoco.mj_forward(c.model, c.data)
        return self._renderers.render(i, c, width, height)

    def close(self) -> None:
        self._renderers.close()
