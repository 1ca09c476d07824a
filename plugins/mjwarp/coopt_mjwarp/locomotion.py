"""The locomotion task on the device: :class:`~coopt_robot.locomotion.LocomotionRunner`'s step math in torch.

:class:`DeviceLocomotion` keeps the runner's configuration (joint limits, initial poses, alive
criteria, observation layout, reset-noise generators: all computed by the runner itself) and
replaces its numpy step by the same formulas on float64 torch tensors on the shard's device,
read from the MuJoCo Warp arrays without copies. :meth:`DeviceLocomotion.step_device` takes and
returns device tensors (what a device batch hands a learner on the same device);
:meth:`DeviceLocomotion.step` copies them to numpy. Reset noise is drawn on the host from each
robot's own generator, so resets equal the CPU runner's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import REWARD_TERMS, LocomotionRunner, LocomotionTask
from coopt_robot.terrain import Terrain

from coopt_mjwarp.shard import MjwarpShard


def _roll_pitch_yaw(q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Roll, pitch and yaw of ``(k, 4)`` quaternions (w, x, y, z), as :func:`coopt_robot.inertia.quat_to_rpy`."""
    w, x, y, z = q.unbind(1)
    roll = torch.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    yaw = torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    pitch = torch.asin(torch.clamp(2.0 * (w * y - z * x), -1.0, 1.0))
    return roll, pitch, yaw


class DeviceLocomotion(LocomotionRunner):
    """Resets, rewards, terminations and observations of the locomotion task, on the shard's device.

    Args:
        shard: The MuJoCo Warp shard (unbuilt).
        robots: One robot description per slot.
        task: The locomotion task.
        features: Design features ``(k, d)`` appended when ``task.append_design``.
        seed: Seed of the reset noise (see :class:`~coopt_robot.locomotion.LocomotionRunner`).
        terrain: The ground (None: the task's).
    """

    shard: MjwarpShard

    def __init__(self, shard: MjwarpShard, robots: list[RobotDescription], task: LocomotionTask,
                 features: np.ndarray | None = None, seed: int | Sequence[int] | None = None,
                 terrain: Terrain | None = None) -> None:
        super().__init__(shard, robots, task, features=features, seed=seed, terrain=terrain)

    def _prepare(self, fmax: int) -> None:
        super()._prepare(fmax)
        dev = self.shard.device

        def t(a: np.ndarray, dtype: torch.dtype = torch.float64) -> torch.Tensor:
            return torch.as_tensor(np.ascontiguousarray(a), dtype=dtype, device=dev)

        self.dev = dev
        self.t_mid, self.t_half_inv, self.t_vel_scale = t(self._mid), t(self._half_inv), t(self._vel_scale)
        self.t_limit_mask, self.t_jmask = t(self._limit_mask, torch.bool), t(self.jmask)
        self.t_elec_w, self.t_stall_w = t(self._elec_w), t(self._stall_w)
        self.t_min_h, self.t_max_pitch = t(self.min_h), t(self.max_pitch)
        self.t_src = t(self._src)
        self.t_gather = t(self._gather, torch.long)
        self.t_h0 = torch.zeros(len(self.robots), dtype=torch.float64, device=dev)
        self.t_potential = torch.zeros_like(self.t_h0)
        self.t_steps = torch.zeros(len(self.robots), dtype=torch.long, device=dev)
        self.t_terms = torch.zeros(len(self.robots), len(REWARD_TERMS), dtype=torch.float64, device=dev)
        terrain = self.terrain
        self._slope_tan = math.tan(terrain.slope) if terrain.kind == "plane" else 0.0
        self.t_heights = None if terrain.heights is None else t(terrain.heights)
        self.t_scan = t(self.task.scan_points)

    # -- the terrain on the device ---------------------------------------------------------------
    def _nominal(self, x: torch.Tensor) -> torch.Tensor:
        return x * self._slope_tan

    def _height(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """:meth:`coopt_robot.terrain.Terrain.height` on tensors (bilinear, 0 outside the field)."""
        h = self.t_heights
        if h is None:
            return self._nominal(x)
        nx, ny = h.shape
        res, (ox, oy) = self.terrain.resolution, self.terrain.origin
        fx, fy = (x - ox) / res, (y - oy) / res
        inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
        fx = torch.clamp(fx, 0, nx - 1 - 1e-9)
        fy = torch.clamp(fy, 0, ny - 1 - 1e-9)
        ix, iy = torch.floor(fx).long(), torch.floor(fy).long()
        tx, ty = fx - ix, fy - iy
        val = (h[ix, iy] * (1 - tx) * (1 - ty) + h[ix + 1, iy] * tx * (1 - ty)
               + h[ix, iy + 1] * (1 - tx) * ty + h[ix + 1, iy + 1] * tx * ty)
        return torch.where(inside, val, torch.zeros_like(val))

    # -- episode control ---------------------------------------------------------------------
    def reset_device(self, indices: np.ndarray | None = None) -> torch.Tensor:
        """Reset robots ``indices`` (all when None); return all observations ``(k, obs_dim)`` on the device."""
        idx = np.arange(len(self.robots)) if indices is None else np.asarray(indices, dtype=np.int64)
        noise = self.task.reset_noise
        jmax = self.jmask.shape[1]
        pos = np.zeros((len(idx), 3))
        q = np.zeros((len(idx), max(jmax, 1)))
        for row, i in enumerate(idx):
            n = self.n_act[i]
            qi = self.init_q[i, :n] + self.rngs[i].uniform(-noise, noise, size=n)
            q[row, :n] = np.where(self.limited[i, :n], np.clip(qi, self.lo[i, :n], self.hi[i, :n]), qi)
            p = np.asarray(self.robots[i].spawn_pos, dtype=np.float64).copy()
            p[2] += float(self.terrain.nominal_height(p[0], p[1]))
            pos[row] = p
        if len(idx):
            self.shard.set_states(idx, pos, q)
        ti = torch.as_tensor(idx, device=self.dev)
        _, h, _, _, _, dist = self._measure_device()
        self.t_h0[ti] = h[ti]
        self.t_potential[ti] = -dist[ti] / self.task.dt
        self.t_steps[ti] = 0
        obs, *_ = self._measure_device()
        return obs

    def reset(self, indices: np.ndarray | list[int] | None = None) -> np.ndarray:
        return self.reset_device(None if indices is None else np.asarray(indices)).cpu().numpy()

    def step_device(self, actions: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """One control step of every robot on the device (no auto-reset).

        Args:
            actions: ``(k, >= A)`` controls (a tensor on any device, or an array); clipped to ``[-1, 1]``.

        Returns:
            ``obs (k, obs_dim)`` float32, ``reward (k,)``, ``terminated``, ``truncated``, ``unstable`` (device tensors).
        """
        bonus, dead, w_progress, w_limit, _, max_speed, max_steps, neg_dt = self._c
        a = torch.as_tensor(actions, dtype=torch.float64, device=self.dev)[:, : self.jmask.shape[1]]
        a = torch.where(torch.isfinite(a), a, torch.zeros_like(a)).clamp(-1.0, 1.0) * self.t_jmask
        self.shard.step(a)
        st = self.shard.state
        checked = torch.cat([st.torso_pos, st.torso_quat, st.q, st.torso_vel, st.qd], 1)
        finite = torch.isfinite(checked).all(1)
        for arr in (st.torso_pos, st.torso_vel, st.link_xy, st.q, st.qd):
            torch.nan_to_num_(arr, nan=0.0, posinf=0.0, neginf=0.0)
        st.torso_quat[~finite] = torch.tensor([1.0, 0.0, 0.0, 0.0], dtype=torch.float64, device=self.dev)
        obs, h, pitch, jscaled, jvel, dist = self._measure_device()
        speed = torch.cat([st.torso_vel, st.qd], 1).abs().amax(1)
        unstable = (speed > max_speed) | ~st.stable | ~finite
        alive_ok = (h > self.t_min_h) & (pitch.abs() < self.t_max_pitch)
        terms = self.t_terms
        terms[:, 0] = torch.where(alive_ok, bonus, -dead)
        potential = dist / neg_dt
        terms[:, 1] = (potential - self.t_potential) * w_progress
        self.t_potential = potential
        terms[:, 2] = (a * jvel).abs().sum(1) * self.t_elec_w
        terms[:, 3] = a.square().sum(1) * self.t_stall_w
        terms[:, 4] = ((jscaled.abs() > 0.99) & self.t_limit_mask).sum(1) * -w_limit
        terms[unstable] = 0.0
        reward = terms.sum(1)
        self.t_steps += 1
        terminated = ~alive_ok | unstable
        truncated = (self.t_steps >= max_steps) & ~terminated
        return obs, reward, terminated, truncated, unstable

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        out = self.step_device(torch.as_tensor(np.asarray(actions, dtype=np.float64)))
        self.last_terms = self.t_terms.cpu().numpy()
        obs, reward, terminated, truncated, unstable = (x.cpu().numpy() for x in out)
        return obs, reward, terminated, truncated, unstable

    # -- measurements -----------------------------------------------------------------------
    def _measure_device(self) -> tuple[torch.Tensor, ...]:
        """:meth:`LocomotionRunner._measure` on the device: ``obs`` float32, height, pitch, scaled joint
        positions and velocities, distance to the target."""
        st = self.shard.state
        target = self._c[4]
        pos = st.torso_pos
        h = pos[:, 2] - self._nominal(pos[:, 0])
        roll, pitch, yaw = _roll_pitch_yaw(st.torso_quat)
        src = self.t_src
        dx = target - st.link_xy[:, 0]
        dy = -st.link_xy[:, 1]
        dist = torch.hypot(dx, dy)
        angle = torch.atan2(dy, dx) - yaw
        src[:, 0] = h - self.t_h0
        src[:, 1] = torch.sin(angle)
        src[:, 2] = torch.cos(angle)
        v = st.torso_vel
        c, s = torch.cos(yaw), torch.sin(yaw)
        src[:, 3] = (c * v[:, 0] + s * v[:, 1]) * 0.3
        src[:, 4] = (c * v[:, 1] - s * v[:, 0]) * 0.3
        src[:, 5] = v[:, 2] * 0.3
        src[:, 6] = roll
        src[:, 7] = pitch
        jscaled = (st.q - self.t_mid) * self.t_half_inv
        jvel = st.qd * self.t_vel_scale
        src[:, self._j0 : self._c0 : 2] = jscaled
        src[:, self._j0 + 1 : self._c0 : 2] = jvel
        if st.contact.shape[1]:
            src[:, self._c0 : self._s0] = st.contact
        if self.n_scan:
            off = self.t_scan
            px = pos[:, 0:1] + c[:, None] * off[None, :, 0] - s[:, None] * off[None, :, 1]
            py = pos[:, 1:2] + s[:, None] * off[None, :, 0] + c[:, None] * off[None, :, 1]
            src[:, self._s0 : self._f0] = self._height(px, py) - pos[:, 2:3]
        obs = torch.take(src, self.t_gather).clamp(-5.0, 5.0).to(torch.float32)
        return obs, h, pitch, jscaled, jvel, dist
