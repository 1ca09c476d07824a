"""The locomotion task and its reward, termination and observations, shared by every rigid engine.

(One module of about 500 lines on purpose: the task's parameters, the engine shard interface and the
runner's vectorised step math share one observation layout, which is easiest to check in one place.)

Semantics follow Roboschool's walkers (PyBullet's ``pybullet_envs``): per control step

- ``alive``: ``+alive_bonus`` while the torso is higher than the robot's ``AliveCriterion.min_height``
  above the nominal ground (and its |pitch| below ``max_abs_pitch``), else ``-dead_cost``; the episode
  terminates on the first step that is not alive;
- ``progress``: the change of the potential ``-distance_to_target / dt`` (target ``target_distance``
  metres ahead along +x), times ``progress_weight``;
- ``electricity``: ``-electricity_cost * mean|a * 0.1 qdot|``; ``stall``: ``-stall_torque_cost * mean a^2``;
- ``joints_at_limit``: ``-joints_at_limit_cost`` per joint whose scaled position exceeds 0.99.

Observations: ``[h - h0, sin, cos of the angle to the target, 0.3 v (heading frame), roll, pitch]``,
then each actuated joint's ``(scaled position, 0.1 velocity)``, then foot contacts, clipped to
``[-5, 5]``; optionally followed by the design features. All engines fill a :class:`RobotState`,
and :class:`LocomotionRunner` turns it into rewards, so the semantics are identical across engines.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from coopt_core.errors import ConfigError
from coopt_core.task import Task
from coopt_robot.description import RobotDescription
from coopt_robot.terrain import SEEDED_TERRAINS, TERRAINS, Terrain, make_terrain

REWARD_TERMS = ("alive", "progress", "electricity", "stall", "joints_at_limit")


class LocomotionTask(Task):
    """Walk forward (+x) as far as possible: Roboschool's default reward and termination.

    Args:
        terrain: ``"level"``, ``"incline"`` (5 degrees uphill) or a height field (``"flat_field"``,
            ``"gaps"``, ``"walls"``).
        terrain_params: Keyword arguments of the terrain (e.g. ``{"degrees": 5}``, ``{"seed": 3}``).
        max_steps: Episode length limit (truncation).
        timestep: Physics step in seconds.
        frame_skip: Physics steps per control step.
        alive_bonus: Reward per step while upright (Roboschool 1; the thesis halves it for the Ant on
            the incline).
        dead_cost: Penalty of the step that falls.
        progress_weight: Weight of the progress term.
        electricity_cost: Weight of ``mean|a * 0.1 qdot|``.
        stall_torque_cost: Weight of ``mean a^2``.
        joints_at_limit_cost: Penalty per joint at its limit.
        target_distance: Distance of the walk target along +x.
        min_height: Override the robot's alive height (None: the robot's own criterion).
        max_abs_pitch: Override the robot's pitch limit (None: the robot's own; a negative value disables it).
        reset_noise: Joint positions start uniformly within this many radians of their initial value.
        append_design: Append the design features to the observation (for design-conditioned
            policies that see one flat vector, e.g. Stable-Baselines3).
        height_scan: Append terrain heights (relative to the torso) at a grid of points around the
            torso, in its heading frame, after the foot contacts.
        scan_x: Forward offsets of the grid (None: N-LIMB's +-0.2 ... +-0.8 m in steps of 0.1).
        scan_y: Sideways offsets of the grid (None: N-LIMB's +-0.1 ... +-0.5 m in steps of 0.1).
        instability_speed: A joint or torso speed above this (rad/s or m/s) counts as a diverged simulation.
        resample_terrain: Draw new obstacles (gaps, walls) for every batch, from the batch's seed,
            instead of the one layout of ``terrain_params``; trainers then start a new batch at
            least once per episode length (``max_steps`` per design), so that training sees a new
            layout regularly and no layout can be learned by heart. No effect on terrains without
            obstacles.
    """

    name = "locomotion"

    def __init__(
        self,
        terrain: str = "level",
        terrain_params: dict[str, Any] | None = None,
        max_steps: int = 1000,
        timestep: float = 0.0165 / 4,
        frame_skip: int = 4,
        alive_bonus: float = 1.0,
        dead_cost: float = 1.0,
        progress_weight: float = 1.0,
        electricity_cost: float = 2.0,
        stall_torque_cost: float = 0.1,
        joints_at_limit_cost: float = 0.1,
        target_distance: float = 1000.0,
        min_height: float | None = None,
        max_abs_pitch: float | None = None,
        reset_noise: float = 0.1,
        append_design: bool = False,
        instability_speed: float = 1000.0,
        height_scan: bool = False,
        scan_x: list[float] | None = None,
        scan_y: list[float] | None = None,
        resample_terrain: bool = False,
    ) -> None:
        terrain_params = dict(terrain_params or {})
        if not isinstance(resample_terrain, (bool, np.bool_)):
            raise ConfigError(f"task.resample_terrain must be true or false; got {resample_terrain!r}.")
        if terrain not in TERRAINS:
            from coopt_core.errors import unknown_name

            raise unknown_name("terrain", terrain, TERRAINS, hint="Set it with task.terrain=NAME.")
        if int(max_steps) < 1 or int(frame_skip) < 1 or not timestep > 0:
            raise ConfigError(
                f"locomotion task: max_steps ({max_steps}) and frame_skip ({frame_skip}) must be >= 1 and "
                f"timestep ({timestep}) > 0."
            )
        super().__init__(
            terrain=terrain, terrain_params=terrain_params, max_steps=int(max_steps), timestep=float(timestep),
            frame_skip=int(frame_skip), alive_bonus=float(alive_bonus), dead_cost=float(dead_cost),
            progress_weight=float(progress_weight), electricity_cost=float(electricity_cost),
            stall_torque_cost=float(stall_torque_cost), joints_at_limit_cost=float(joints_at_limit_cost),
            target_distance=float(target_distance), min_height=min_height, max_abs_pitch=max_abs_pitch,
            reset_noise=float(reset_noise), append_design=bool(append_design),
            instability_speed=float(instability_speed), height_scan=bool(height_scan),
            scan_x=None if scan_x is None else [float(v) for v in scan_x],
            scan_y=None if scan_y is None else [float(v) for v in scan_y],
            resample_terrain=bool(resample_terrain),
        )
        self.terrain_obj: Terrain = make_terrain(terrain, **terrain_params)
        sx = np.asarray(scan_x if scan_x is not None else _nlimb_offsets(0.2, 0.8), dtype=np.float64)
        sy = np.asarray(scan_y if scan_y is not None else _nlimb_offsets(0.1, 0.5), dtype=np.float64)
        gx, gy = np.meshgrid(sx, sy, indexing="ij")
        self.scan_points = np.stack([gx.reshape(-1), gy.reshape(-1)], axis=1)
        """Offsets ``(P, 2)`` of the height-scan points in the torso's heading frame."""

    def __getattr__(self, item: str) -> Any:
        params = self.__dict__.get("params", {})
        if item in params:
            return params[item]
        raise AttributeError(item)

    @property
    def resamples_terrain(self) -> bool:
        """Whether each batch draws its own obstacle layout (see ``resample_terrain``)."""
        return bool(self.params.get("resample_terrain")) and self.params["terrain"] in SEEDED_TERRAINS

    @property
    def batch_lifetime(self) -> int | None:
        """One episode length (``max_steps``) where each batch draws its own obstacles, else None."""
        return int(self.params["max_steps"]) if self.resamples_terrain else None

    def terrain_for(self, seed: int | None) -> Terrain:
        """The terrain of a batch started with ``seed``: a layout drawn from it when the task
        resamples its obstacles, else the task's one terrain."""
        if not self.resamples_terrain or seed is None:
            return self.terrain_obj
        params = {**self.params["terrain_params"], "seed": int(seed) % (2**31 - 1)}
        return make_terrain(self.params["terrain"], **params)

    @property
    def dt(self) -> float:
        """Control step in seconds."""
        return self.params["timestep"] * self.params["frame_skip"]


def _nlimb_offsets(lo: float, hi: float) -> list[float]:
    pos = np.round(np.arange(lo, hi + 1e-9, 0.1), 6)
    return sorted([*(-pos), *pos])


def _rpy_terms() -> tuple[np.ndarray, np.ndarray]:
    """Coefficients turning the 16 products ``q_i q_j`` (w, x, y, z) into the arguments of roll, yaw, pitch."""
    c = np.zeros((4, 4, 5))
    w, x, y, z = range(4)
    c[w, x, 0] = c[y, z, 0] = 2.0  # roll:  atan2(2 (wx + yz), 1 - 2 (xx + yy))
    c[w, z, 1] = c[x, y, 1] = 2.0  # yaw:   atan2(2 (wz + xy), 1 - 2 (yy + zz))
    c[x, x, 2] = c[y, y, 2] = -2.0
    c[y, y, 3] = c[z, z, 3] = -2.0
    c[w, y, 4], c[z, x, 4] = 2.0, -2.0  # pitch: asin(2 (wy - zx))
    return c.reshape(16, 5), np.array([0.0, 0.0, 1.0, 1.0, 0.0])


_RPY_C, _RPY_0 = _rpy_terms()


def _roll_pitch_yaw(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~coopt_robot.inertia.quat_to_rpy` of ``(k, 4)`` quaternions as three ``(k,)`` arrays.

    The same formulas, evaluated with a handful of numpy calls for the whole batch (the products of
    quaternion components, then one matrix product), equal to it up to rounding.
    """
    products = (q[:, :, None] * q[:, None, :]).reshape(len(q), 16)
    t = products @ _RPY_C
    t += _RPY_0
    roll_yaw = np.arctan2(t[:, 0:2], t[:, 2:4])
    pitch = np.arcsin(np.clip(t[:, 4], -1.0, 1.0))
    return roll_yaw[:, 0], pitch, roll_yaw[:, 1]


@dataclass
class RobotState:
    """What an engine reports about ``k`` robots after a step (arrays padded to the largest robot).

    Engines fill the arrays in place. :meth:`zeros` makes them column views of one block, so that
    the runner can check them all for NaN/Inf at once.

    Attributes:
        torso_pos: ``(k, 3)`` world position of the root link frame.
        torso_quat: ``(k, 4)`` its orientation (w, x, y, z).
        torso_vel: ``(k, 3)`` world linear velocity of the torso.
        link_xy: ``(k, 2)`` mean x, y of all link frames (Roboschool's ``body_xyz``).
        q: ``(k, J)`` actuated joint positions.
        qd: ``(k, J)`` actuated joint velocities.
        contact: ``(k, F)`` 1.0 where a foot touches the ground.
        stable: ``(k,)`` False where the engine reported a divergence.
        checked: ``(k, 10 + 2 J)`` view of ``torso_pos, torso_quat, q, torso_vel, qd`` side by side
            (None when the arrays were not made by :meth:`zeros`).
    """

    torso_pos: np.ndarray
    torso_quat: np.ndarray
    torso_vel: np.ndarray
    link_xy: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    contact: np.ndarray
    stable: np.ndarray
    checked: np.ndarray | None = None

    @staticmethod
    def zeros(k: int, n_joints: int, n_feet: int) -> RobotState:
        """Preallocated state for ``k`` robots."""
        j, f = n_joints, max(n_feet, 0)
        # columns: torso_pos 3 | torso_quat 4 | q J | torso_vel 3 | qd J | link_xy 2 | contact F
        block = np.zeros((k, 12 + 2 * j + f))
        block[:, 3] = 1.0
        v = 7 + j
        return RobotState(block[:, 0:3], block[:, 3:7], block[:, v : v + 3], block[:, v + 3 + j : v + 5 + j],
                          block[:, 7:v], block[:, v + 3 : v + 3 + j], block[:, v + 5 + j :], np.ones(k, dtype=bool),
                          checked=block[:, : v + 3 + j])


class RigidShard(abc.ABC):
    """``k`` robots simulated by one engine instance in one process (the engine-specific part).

    Engines implement building, resetting, stepping and reading; :class:`LocomotionRunner` does the rest.
    An engine whose robots can hand over their state overrides :meth:`snapshot_robot` and
    :meth:`restore_robot` (the optional capability that makes its batches snapshot, see
    :class:`coopt_robot.batch.RigidWorker`), and may add the state of the whole shard
    (:meth:`snapshot_shard`).

    Attributes:
        engine: Name of the engine, recorded in snapshots (a snapshot restores only into its engine).
    """

    robots: list[RobotDescription]
    engine: ClassVar[str] = ""

    @abc.abstractmethod
    def build(self, robots: list[RobotDescription], terrain: Terrain, task: LocomotionTask) -> None:
        """(Re)build the models of ``robots`` on ``terrain`` (never reconnecting an engine)."""

    @abc.abstractmethod
    def set_state(self, i: int, root_pos: np.ndarray, q: np.ndarray) -> None:
        """Put robot ``i`` at rest at ``root_pos`` (spawn orientation) with actuated joints at ``q``."""

    @abc.abstractmethod
    def step(self, actions: np.ndarray) -> None:
        """Apply controls ``(k, A)`` in ``[-1, 1]`` (torque = gear * control) for ``frame_skip`` physics steps."""

    @abc.abstractmethod
    def read(self, out: RobotState) -> None:
        """Fill ``out`` with the robots' current state."""

    def render(self, i: int, width: int, height: int) -> np.ndarray:
        """An RGB frame ``(height, width, 3)`` of robot ``i``."""
        raise NotImplementedError

    def close(self) -> None:
        """Free engine resources."""

    # -- snapshots (optional) ------------------------------------------------------------------
    def snapshot_robot(self, i: int) -> dict[str, Any] | None:
        """Everything robot ``i``'s next steps and reads depend on (numpy arrays and numbers, copies),
        or None: the engine cannot snapshot (the default)."""
        return None

    def restore_robot(self, i: int, state: dict[str, Any]) -> None:
        """Inverse of :meth:`snapshot_robot`, on a shard built for the same robots.

        Raises:
            ConfigError: Where the state does not fit the robot, or the engine takes no snapshots.
        """
        raise ConfigError(f"The {type(self).__name__} engine takes no snapshots: it cannot restore one.")

    def snapshot_shard(self) -> dict[str, Any] | None:
        """State of the whole shard besides its robots' (an engine's solver caches), or None (the default).

        It restores only into a shard of the same robots cut the same way (:meth:`restore_shard`,
        after :meth:`restore_robot` of each robot); a shard cut otherwise continues from its robots'
        states alone.
        """
        return None

    def restore_shard(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`snapshot_shard` (ConfigError where the state does not fit)."""


class LocomotionRunner:
    """Runs the locomotion task over a :class:`RigidShard`: resets, rewards, terminations, observations.

    Args:
        shard: The engine's shard (unbuilt).
        robots: One robot description per slot.
        task: The locomotion task.
        features: Design features ``(k, d)`` appended when ``task.append_design``.
        seed: Seed of the reset noise: one per robot (each robot draws from its own generator, so a
            batch's numbers do not depend on how it is split into shards), or one for all.
        terrain: The ground (None: the task's ``terrain_obj``).
    """

    def __init__(self, shard: RigidShard, robots: list[RobotDescription], task: LocomotionTask,
                 features: np.ndarray | None = None, seed: int | Sequence[int] | None = None,
                 terrain: Terrain | None = None) -> None:
        self.shard = shard
        self.task = task
        self.terrain = task.terrain_obj if terrain is None else terrain
        self.features = None if features is None else np.asarray(features, dtype=np.float32).reshape(len(robots), -1)
        self.set_robots(robots, self.features)
        self.seed_robots(seed)

    def seed_robots(self, seed: int | Sequence[int] | None) -> None:
        """Seed the reset noise: one seed per robot, or one spread over all of them."""
        k = len(self.robots)
        if seed is None or isinstance(seed, (int, np.integer)):
            self.rngs = [np.random.default_rng(c) for c in np.random.SeedSequence(seed).spawn(k)]
            return
        if len(seed) != k:
            raise ValueError(f"seed_robots got {len(seed)} seeds for {k} robots")
        self.rngs = [np.random.default_rng(int(sd)) for sd in seed]

    # -- configuration -------------------------------------------------------------------------
    def set_terrain(self, terrain: Terrain) -> None:
        """Rebuild the shard on another ground (e.g. a resampled obstacle layout)."""
        self.terrain = terrain
        self.set_robots(self.robots, self.features)

    def set_robots(self, robots: list[RobotDescription], features: np.ndarray | None = None) -> None:
        """Rebuild the shard for new robots (e.g. a new design per episode)."""
        task = self.task
        self.robots = list(robots)
        if hasattr(self, "rngs") and len(self.rngs) != len(self.robots):
            self.seed_robots(None)  # a new number of robots: fresh generators
        if features is not None:
            self.features = np.asarray(features, dtype=np.float32).reshape(len(robots), -1)
        self.shard.build(self.robots, self.terrain, task)
        k = len(self.robots)
        self.n_act = np.array([r.num_actuators for r in self.robots])
        self.n_feet = np.array([len(r.feet) for r in self.robots])
        jmax, fmax = int(self.n_act.max()), int(self.n_feet.max()) if k else 0
        self.lo = np.zeros((k, jmax))
        self.hi = np.ones((k, jmax))
        self.limited = np.zeros((k, jmax), dtype=bool)
        self.jmask = np.arange(jmax)[None, :] < self.n_act[:, None]
        self.init_q = np.zeros((k, jmax))
        self.min_h = np.zeros(k)
        self.max_pitch = np.full(k, np.inf)
        for i, r in enumerate(self.robots):
            joints = {j.name: j for j in r.joints()}
            for a, act in enumerate(r.actuators):
                j = joints[act.joint]
                if j.range is not None:
                    self.lo[i, a], self.hi[i, a] = j.range
                    self.limited[i, a] = True
                    self.init_q[i, a] = np.clip(j.initial, *j.range)
                else:
                    self.init_q[i, a] = j.initial
            self.min_h[i] = r.alive.min_height if task.min_height is None else task.min_height
            pitch = r.alive.max_abs_pitch if task.max_abs_pitch is None else task.max_abs_pitch
            self.max_pitch[i] = np.inf if pitch is None or pitch < 0 else pitch
        self.obs_sizes = 8 + 2 * self.n_act + self.n_feet
        self.n_scan = len(task.scan_points) if task.height_scan else 0
        self.obs_sizes = self.obs_sizes + self.n_scan
        if task.append_design and self.features is not None:
            self.obs_sizes = self.obs_sizes + self.features.shape[1]
        self.obs_dim = int(self.obs_sizes.max())
        self.uniform = bool(np.all(self.n_act == self.n_act[0]) and np.all(self.n_feet == self.n_feet[0]))
        self.state = RobotState.zeros(k, jmax, fmax)
        self.h0 = np.zeros(k)
        self.potential = np.zeros(k)
        self.steps = np.zeros(k, dtype=np.int64)
        self.last_terms = np.zeros((k, len(REWARD_TERMS)))
        self._prepare(fmax)

    def _prepare(self, fmax: int) -> None:
        """Constants and buffers of the vectorised step math (see :meth:`_measure`)."""
        t = self.task
        k, jmax = self.jmask.shape
        # scaled joint position = (q - mid) * half_inv: identity for unlimited joints, 0 for padding
        self._mid = np.where(self.limited, 0.5 * (self.lo + self.hi), 0.0)
        self._half_inv = np.where(self.limited, 2.0 / (self.hi - self.lo), 1.0) * self.jmask
        self._vel_scale = 0.1 * self.jmask
        self._limit_mask = self.limited & self.jmask
        n = np.maximum(self.n_act, 1)
        self._elec_w = -t.electricity_cost / n
        self._stall_w = -t.stall_torque_cost / n
        self._c = (t.alive_bonus, t.dead_cost, t.progress_weight, t.joints_at_limit_cost, t.target_distance,
                   t.instability_speed, t.max_steps, -t.dt)
        # every observation is gathered from one source row per robot:
        # 8 torso values | (scaled q, 0.1 qd) interleaved | contacts | height scan | design features
        nf = self.features.shape[1] if (t.append_design and self.features is not None) else 0
        self._j0, self._c0 = 8, 8 + 2 * jmax
        self._s0 = self._c0 + fmax
        self._f0 = self._s0 + self.n_scan
        width = self._f0 + nf + 1  # the last column stays 0: padding gathers it
        self._src = np.zeros((k, width))
        if nf:
            self._src[:, self._f0 : self._f0 + nf] = self.features
        gather = np.full((k, self.obs_dim), width - 1)
        for i in range(k):
            n_a, n_f = int(self.n_act[i]), int(self.n_feet[i])
            cols = np.concatenate([np.arange(8), self._j0 + np.arange(2 * n_a), self._c0 + np.arange(n_f),
                                   self._s0 + np.arange(self.n_scan), self._f0 + np.arange(nf)])
            gather[i, : cols.size] = cols
        self._gather = gather + width * np.arange(k)[:, None]
        self._jscaled = self._src[:, self._j0 : self._c0 : 2]
        self._jvel = self._src[:, self._j0 + 1 : self._c0 : 2]
        self._tmp = np.zeros((k, jmax))

    # -- episode control ---------------------------------------------------------------------
    def reset(self, indices: np.ndarray | list[int] | None = None) -> np.ndarray:
        """Reset the robots at ``indices`` (all when None); return all observations ``(k, obs_dim)``."""
        idx = np.arange(len(self.robots)) if indices is None else np.asarray(indices, dtype=int)
        noise = self.task.reset_noise
        for i in idx:
            n = self.n_act[i]
            q = self.init_q[i, :n] + self.rngs[i].uniform(-noise, noise, size=n)
            q = np.where(self.limited[i, :n], np.clip(q, self.lo[i, :n], self.hi[i, :n]), q)
            r = self.robots[i]
            pos = np.asarray(r.spawn_pos, dtype=np.float64).copy()
            pos[2] += float(self.terrain.nominal_height(pos[0], pos[1]))
            self.shard.set_state(int(i), pos, q)
        self.shard.read(self.state)
        obs, h, _, _, _, dist = self._measure()
        self.h0[idx] = h[idx]
        self.potential[idx] = -dist[idx] / self.task.dt
        self.steps[idx] = 0
        obs, _, _, _, _, _ = self._measure()
        return obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance every robot by one control step (no auto-reset).

        Args:
            actions: ``(k, A)`` controls; clipped to ``[-1, 1]``, padding ignored.

        Returns:
            ``obs (k, obs_dim)``, ``reward (k,)``, ``terminated (k,)``, ``truncated (k,)``, ``unstable (k,)``.
        """
        bonus, dead, w_progress, w_limit, _, max_speed, max_steps, neg_dt = self._c
        a = np.asarray(actions, dtype=np.float64)[:, : self.jmask.shape[1]]
        a = np.where(np.isfinite(a), a, 0.0)
        np.clip(a, -1.0, 1.0, out=a)
        a *= self.jmask
        self.shard.step(a)
        st = self.state
        self.shard.read(st)
        if st.checked is not None:
            finite = np.isfinite(st.checked).all(1)
        else:
            finite = (np.isfinite(st.torso_pos).all(1) & np.isfinite(st.q).all(1) & np.isfinite(st.qd).all(1)
                      & np.isfinite(st.torso_vel).all(1) & np.isfinite(st.torso_quat).all(1))
        all_finite = finite.all()
        if not all_finite:
            for arr in (st.torso_pos, st.torso_vel, st.link_xy, st.q, st.qd):
                np.nan_to_num(arr, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
            st.torso_quat[~finite] = (1.0, 0.0, 0.0, 0.0)
        obs, h, pitch, jscaled, jvel, dist = self._measure()
        if st.checked is not None:  # torso_vel and qd are side by side in the block
            fast = np.abs(st.checked[:, 7 + st.q.shape[1] :]).max(1) > max_speed
        else:
            fast = (np.abs(st.qd).max(1, initial=0.0) > max_speed) | (np.abs(st.torso_vel).max(1) > max_speed)
        unstable = fast | ~st.stable
        if not all_finite:
            unstable |= ~finite
        alive_ok = (h > self.min_h) & (np.abs(pitch) < self.max_pitch)
        k = len(self.robots)
        terms = np.empty((k, len(REWARD_TERMS)))
        terms[:, 0] = np.where(alive_ok, bonus, -dead)
        potential = dist / neg_dt  # = -dist / dt, bit for bit
        np.subtract(potential, self.potential, out=terms[:, 1])
        terms[:, 1] *= w_progress
        self.potential = potential
        # actions and joint values are 0 in the padding, so plain row sums average over real joints
        np.multiply(a, jvel, out=self._tmp)
        np.abs(self._tmp, out=self._tmp)
        np.multiply(self._tmp.sum(1), self._elec_w, out=terms[:, 2])
        np.square(a, out=self._tmp)
        np.multiply(self._tmp.sum(1), self._stall_w, out=terms[:, 3])
        at_limit = ((np.abs(jscaled) > 0.99) & self._limit_mask).sum(1)
        np.multiply(at_limit, -w_limit, out=terms[:, 4])
        terms[unstable] = 0.0
        self.last_terms = terms
        reward = terms.sum(1)
        self.steps += 1
        terminated = ~alive_ok | unstable
        truncated = (self.steps >= max_steps) & ~terminated
        return obs, reward, terminated, truncated, unstable

    # -- measurements -----------------------------------------------------------------------
    def _measure(self) -> tuple[np.ndarray, ...]:
        """Observations and the quantities the rewards need, for all robots at once.

        Returns:
            ``obs (k, obs_dim)`` float32, height above the nominal ground, pitch, scaled joint
            positions, scaled joint velocities (views, valid until the next call) and distance to
            the target.
        """
        st = self.state
        target = self._c[4]
        pos = st.torso_pos
        h = pos[:, 2] - self.terrain.nominal_height(pos[:, 0], pos[:, 1])
        roll, pitch, yaw = _roll_pitch_yaw(st.torso_quat)
        src = self._src
        dx = target - st.link_xy[:, 0]
        dy = -st.link_xy[:, 1]
        dist = np.hypot(dx, dy)
        angle = np.arctan2(dy, dx)
        angle -= yaw
        np.subtract(h, self.h0, out=src[:, 0])
        np.sin(angle, out=src[:, 1])
        np.cos(angle, out=src[:, 2])
        v = st.torso_vel
        c, s = np.cos(yaw), np.sin(yaw)
        vx, vy = v[:, 0], v[:, 1]
        np.multiply(c * vx + s * vy, 0.3, out=src[:, 3])
        np.multiply(c * vy - s * vx, 0.3, out=src[:, 4])
        np.multiply(v[:, 2], 0.3, out=src[:, 5])
        src[:, 6] = roll
        src[:, 7] = pitch
        jscaled, jvel = self._jscaled, self._jvel
        np.subtract(st.q, self._mid, out=self._tmp)
        np.multiply(self._tmp, self._half_inv, out=jscaled)
        np.multiply(st.qd, self._vel_scale, out=jvel)
        if st.contact.shape[1]:
            src[:, self._c0 : self._s0] = st.contact
        if self.n_scan:
            src[:, self._s0 : self._f0] = self._scan(pos, c, s)
        obs = np.empty(self._gather.shape, dtype=np.float32)
        np.clip(np.take(src, self._gather), -5.0, 5.0, out=obs)
        return obs, h, pitch, jscaled, jvel, dist

    def _scan(self, pos: np.ndarray, cos_yaw: np.ndarray, sin_yaw: np.ndarray) -> np.ndarray:
        """Terrain heights minus torso height at the scan points, ``(k, P)``."""
        off = self.task.scan_points
        px = pos[:, 0:1] + cos_yaw[:, None] * off[None, :, 0] - sin_yaw[:, None] * off[None, :, 1]
        py = pos[:, 1:2] + sin_yaw[:, None] * off[None, :, 0] + cos_yaw[:, None] * off[None, :, 1]
        return self.terrain.height(px, py) - pos[:, 2:3]
