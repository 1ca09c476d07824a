"""The PyBullet engine part of the locomotion runner.

One DIRECT client per shard (per worker process); its ``k`` robots stand in parallel lanes of one
world (4 m apart along y, collision filters keep them from touching each other) and advance with a
single ``stepSimulation`` per control step (``numSubSteps = frame_skip``, as Roboschool). Robots are
built by :func:`coopt_pybullet.build.create_robot`. The physics client has PyBullet's TinyRenderer
unloaded (it would mesh every new body for drawing: 90% of a rebuild); frames come from a
:class:`~coopt_pybullet.render.Viewer` opened at the first ``render``.

Rebuilds. A new design in a slot removes the old body and builds the new one; a slot whose
description is unchanged keeps its body. The client is never reconnected (see ``SHAPE_BUDGET``).

Joint damping. PyBullet's ``jointDamping`` is an explicit torque ``-c qdot`` per physics step,
unstable once ``dt c / I > 2`` (a graph-grammar ball joint's roll hinge turns a thin limb, I ~ 6e-4
kg m^2, against c = 1..3 at dt = 4.1 ms). It is kept where the joint's own link makes ``dt c / I``
small (Roboschool's robots: unchanged); for the other joints each control step sets a zero-velocity
motor whose force is capped at ``c |qdot|`` (the joint's last measured speed): the solver applies
that viscous torque but never more than stops the joint, so damping dissipates and cannot diverge.

Joint stiffness (MuJoCo's semantics: ``tau = -k q`` towards position 0, evaluated every physics
step from that step's position). PyBullet's PD controller (``PD_CONTROL``) adds its torque every
physics step and, inside one ``stepSimulation`` of ``n`` sub-steps, its torques accumulate until the
step ends. So each spring joint gets a PD controller ``-k dt qdot`` and each control step adds the
torque ``-k q_0 + k dt qdot_0`` (the state at the control step's start): with PyBullet's semi-implicit
integration ``q_s = q_{s-1} + dt qdot_s`` the accumulated torque at sub-step ``s`` is exactly
``-k q_{s-1}``, an explicit spring per physics step (stable while ``dt sqrt(k / I) < 2``), at no
Python cost per sub-step. Joint armature: see :func:`coopt_pybullet.build.link_mass_properties`.

Resetting with reset noise lifts a robot whose limbs were swung into the ground clear of it.

Snapshots (:meth:`~coopt_robot.locomotion.RigidShard.snapshot_robot`): a robot's snapshot is its base pose and
velocity and every movable joint's position and velocity as PyBullet reports them (restored with
``resetBasePositionAndOrientation``, ``resetBaseVelocity`` and ``resetJointState``), with the joint
state its next spring and damping torques start from; the shard's snapshot is the world's
``saveBullet`` file. Restored into a batch cut into the same shards, the world file puts back what
the API does not hand over (the base orientation's last bit, the contact solver's state) and
the robots step on bit for bit; cut otherwise, they continue from their own states to within
rounding (``plugins/pybullet/tests/test_snapshots.py`` measures both).
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, ClassVar

import numpy as np
import pybullet as p
from coopt_robot.description import RobotDescription
from coopt_robot.locomotion import LocomotionTask, RigidShard, RobotState
from coopt_robot.terrain import Terrain

from coopt_core.batch import restore_array, snapshot_part
from coopt_core.errors import ConfigError
from coopt_pybullet.build import (
    EXPLICIT_DAMPING_LIMIT,
    LANE,
    BuiltRobot,
    create_robot,
    make_ground,
    xyzw,
)

__all__ = ["EXPLICIT_DAMPING_LIMIT", "LANE", "SHAPE_BUDGET", "PybulletShard"]

SHAPE_BUDGET = 10_000
"""Collision shapes a client may accumulate before the next rebuild resets its whole world. PyBullet
refuses to free a shape that a removed body used (about 3 KB each; 13 per Ant design), but
``resetSimulation`` frees them all; one full rebuild per ~750 Ant designs costs well under 1%."""


def _unload_renderer(client: int) -> None:
    """Drop the TinyRenderer plugin of ``client`` (it cannot be loaded again into that client)."""
    pid = p.loadPlugin("tinyRendererPlugin", physicsClientId=client)  # the id of the built-in one
    if pid >= 0:
        p.unloadPlugin(pid, physicsClientId=client)


def _same_body(a: RobotDescription, b: RobotDescription) -> bool:
    """Whether ``b`` builds the same body as ``a`` (everything but names, metadata and the alive criterion)."""
    if a is b:
        return True
    try:
        return bool(a.root == b.root and a.root_joint == b.root_joint and a.actuators == b.actuators
                    and tuple(a.spawn_pos) == tuple(b.spawn_pos) and tuple(a.spawn_quat) == tuple(b.spawn_quat)
                    and a.feet == b.feet and a.self_collision == b.self_collision)
    except ValueError:  # numpy arrays somewhere inside: treat as different
        return False


class PybulletShard(RigidShard):
    """``k`` robots in one PyBullet DIRECT client.

    Args:
        solver_iterations: Constraint solver iterations (Roboschool: 5).
        limit_force: Largest force (torque) a joint limit may apply.
        armature: Model joint armature as rotor inertia (False: ignore it, as PyBullet's MJCF loader
            and ``pybullet_envs``' Roboschool robots do).
    """

    engine: ClassVar[str] = "pybullet"

    def __init__(self, solver_iterations: int = 5, limit_force: float = 1e4, armature: bool = True) -> None:
        self.client = p.connect(p.DIRECT)
        _unload_renderer(self.client)
        self.limit_force = limit_force
        self.solver_iterations = solver_iterations
        self.armature = bool(armature)
        self.robots: list[RobotDescription] = []
        self.built: list[BuiltRobot] = []
        self._terrain: Terrain | None = None
        self._ground: list[int] = []
        self._dt = (0.0, 0)
        self._n_lanes = 0
        self._viewer = None
        self._robot_of_body: dict[int, int] = {}
        self._ground_set: set[int] = set()
        self._stateful: list[int] = []
        self._shapes_made = 0

    # -- world -------------------------------------------------------------------------------
    def _setup_world(self, terrain: Terrain, task: LocomotionTask, lanes: int) -> None:
        c = self.client
        same_terrain = (self._terrain is not None and terrain.key == self._terrain.key
                        and (terrain.kind == "plane" or lanes <= self._n_lanes))
        if same_terrain and self._dt == (task.timestep, task.frame_skip) and self._shapes_made <= SHAPE_BUDGET:
            return
        for b in self.built:  # spring controllers outlive resetSimulation
            b.release(c)
        p.resetSimulation(physicsClientId=c)
        self.built = []
        p.setGravity(0, 0, -9.8, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=task.timestep * task.frame_skip,
                                    numSolverIterations=self.solver_iterations, numSubSteps=task.frame_skip,
                                    physicsClientId=c)
        self._ground = make_ground(c, terrain, lanes)
        self._shapes_made = 0
        self._terrain = terrain
        self._dt = (task.timestep, task.frame_skip)
        self._n_lanes = lanes

    def build(self, robots: list[RobotDescription], terrain: Terrain, task: LocomotionTask) -> None:
        self._setup_world(terrain, task, len(robots))
        c, old = self.client, self.built
        keep = [i < len(old) and _same_body(old[i].robot, r) for i, r in enumerate(robots)]
        # every replaced body goes before any new one is made: then the world (and so every
        # trajectory) is the same as a freshly built one's, whatever was built before
        for i, b in enumerate(old):
            if i >= len(keep) or not keep[i]:
                b.release(c)
        built = []
        for i, r in enumerate(robots):
            if keep[i]:
                old[i].robot = r
                built.append(old[i])  # an unchanged design keeps its body
            else:
                built.append(create_robot(c, r, i * LANE, self._dt[0], self.limit_force, self.armature))
                self._shapes_made += len(built[-1].shapes)
        self.robots = list(robots)
        self.built = built
        self._robot_of_body = {b.body: i for i, b in enumerate(self.built)}
        self._stateful = [i for i, b in enumerate(self.built) if b.damped or b.spring_joints]
        self._ground_set = set(self._ground)

    # -- episode -----------------------------------------------------------------------------
    def set_state(self, i: int, root_pos: np.ndarray, q: np.ndarray) -> None:
        c, b, r = self.client, self.built[i], self.robots[i]
        if r.root_joint == "planar":
            for jidx, val in zip(b.root_joints, (root_pos[0] - r.spawn_pos[0], root_pos[2] - r.spawn_pos[2], 0.0)):
                p.resetJointState(b.body, jidx, val, 0.0, physicsClientId=c)
        else:
            frame = ([root_pos[0], root_pos[1] + b.lane_y, root_pos[2]], xyzw(r.spawn_quat))
            com = p.multiplyTransforms(*frame, *b.base_inertial)
            p.resetBasePositionAndOrientation(b.body, com[0], com[1], physicsClientId=c)
            p.resetBaseVelocity(b.body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for jidx, val in zip(b.joints, q):
            p.resetJointState(b.body, jidx, float(val), 0.0, physicsClientId=c)
        b.q = np.array(q, dtype=np.float64)
        b.qd = np.zeros(len(b.joints))
        b.state_fresh = True
        depth = self._penetration(b)
        if depth > 0.0:
            # reset noise can swing a limb into the ground; PyBullet resolves such an overlap with a
            # large corrective impulse, so the robot starts lifted clear of it instead
            if r.root_joint == "planar":
                p.resetJointState(b.body, b.root_joints[1], root_pos[2] - r.spawn_pos[2] + depth, 0.0,
                                  physicsClientId=c)
            else:
                com_pos, com_orn = p.getBasePositionAndOrientation(b.body, physicsClientId=c)
                p.resetBasePositionAndOrientation(b.body, [com_pos[0], com_pos[1], com_pos[2] + depth], com_orn,
                                                  physicsClientId=c)

    def _penetration(self, b: BuiltRobot) -> float:
        """How far robot ``b``'s lowest collision box reaches below the ground under it (0 if clear)."""
        c, terrain = self.client, self._terrain
        assert terrain is not None
        lows = [p.getAABB(b.body, li, physicsClientId=c) for li in ([-1] if b.has_base_link else []) + b.links]
        lo = np.array([a[0] for a in lows])
        hi = np.array([a[1] for a in lows])
        ground = terrain.height(0.5 * (lo[:, 0] + hi[:, 0]), 0.5 * (lo[:, 1] + hi[:, 1]) - b.lane_y)
        return float(max(0.0, np.max(ground - lo[:, 2])))

    def _spring_torque(self, b: BuiltRobot) -> np.ndarray:
        """``-k q_0 + k dt qdot_0`` per spring joint: with the PD controllers, ``-k q`` every physics step."""
        act = b.spring_of_actuator
        if b.state_fresh and (act >= 0).all():
            q, qd = b.q[act], b.qd[act]
        else:
            js = p.getJointStates(b.body, b.spring_joints, physicsClientId=self.client)
            q = np.array([s[0] for s in js])
            qd = np.array([s[1] for s in js])
        return b.spring_k * (b.spring_dt * qd - q)

    def step(self, actions: np.ndarray) -> None:
        c = self.client
        for i, b in enumerate(self.built):
            n = len(b.joints)
            if b.damped:
                p.setJointMotorControlArray(b.body, b.joints, p.VELOCITY_CONTROL, targetVelocities=[0.0] * n,
                                            forces=(b.motor_damping * np.abs(b.qd)).tolist(), physicsClientId=c)
            tau = b.gear * actions[i, :n]
            if b.spring_joints:
                spring = self._spring_torque(b)
                act = b.spring_of_actuator
                on = act >= 0
                tau[act[on]] += spring[on]
                if not on.all():
                    p.setJointMotorControlArray(b.body, [j for j, o in zip(b.spring_joints, on) if not o],
                                                p.TORQUE_CONTROL, forces=spring[~on].tolist(), physicsClientId=c)
            p.setJointMotorControlArray(b.body, b.joints, p.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=c)
            b.state_fresh = False
        p.stepSimulation(physicsClientId=c)

    def read(self, out: RobotState) -> None:
        c = self.client
        J = out.q.shape[1]
        # one row per robot in the column order of ``out.checked`` (torso_pos, torso_quat, q, torso_vel,
        # qd), stored with one numpy call: per-robot numpy assignments cost more than the engine queries
        rows, link_xy = [], []
        for b in self.built:
            if b.has_base_link:
                com_pos, com_orn = p.getBasePositionAndOrientation(b.body, physicsClientId=c)
                fpos, forn = p.multiplyTransforms(com_pos, com_orn, *b.base_inertial_inv)
                (vx, vy, vz), (wx, wy, wz) = p.getBaseVelocity(b.body, physicsClientId=c)
                # velocity of the link frame origin (MuJoCo's free-joint velocity), not of the COM
                rx, ry, rz = fpos[0] - com_pos[0], fpos[1] - com_pos[1], fpos[2] - com_pos[2]
                vel = (vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx)
                sx, sy, count = fpos[0], fpos[1], 1
            else:
                ls = p.getLinkState(b.body, b.torso_link, computeLinkVelocity=1, physicsClientId=c)
                fpos, forn, vel = ls[4], ls[5], ls[6]
                sx, sy, count = 0.0, 0.0, 0
            for st in p.getLinkStates(b.body, b.links, physicsClientId=c):
                sx += st[4][0]
                sy += st[4][1]
                count += 1
            link_xy.append((sx / count, sy / count - b.lane_y))
            js = p.getJointStates(b.body, b.joints, physicsClientId=c) if b.joints else ()
            pad = [0.0] * (J - len(js))
            rows.append([fpos[0], fpos[1] - b.lane_y, fpos[2], forn[3], forn[0], forn[1], forn[2],
                         *[s[0] for s in js], *pad, *vel, *[s[1] for s in js], *pad])
        block = np.array(rows, dtype=np.float64).reshape(len(self.built), 10 + 2 * J)
        if out.checked is not None:
            out.checked[:] = block
        else:
            out.torso_pos[:], out.torso_quat[:], out.q[:] = block[:, 0:3], block[:, 3:7], block[:, 7 : 7 + J]
            out.torso_vel[:], out.qd[:] = block[:, 7 + J : 10 + J], block[:, 10 + J :]
        out.link_xy[:] = link_xy
        for i in self._stateful:  # the joint state the next step's spring and damping torques start from
            b, n = self.built[i], len(self.built[i].joints)
            b.q, b.qd = block[i, 7 : 7 + n], block[i, 10 + J : 10 + J + n]
            b.state_fresh = True
        out.stable[:] = True
        if out.contact.shape[1]:
            # one query for the whole world instead of one per robot
            out.contact[:] = 0.0
            ground = self._ground_set
            for cp in p.getContactPoints(physicsClientId=c):
                a, b2 = cp[1], cp[2]
                if b2 in ground and a in self._robot_of_body:
                    i, link = self._robot_of_body[a], cp[3]
                elif a in ground and b2 in self._robot_of_body:
                    i, link = self._robot_of_body[b2], cp[4]
                else:
                    continue
                k = self.built[i].foot_of_link.get(link, -1)
                if k >= 0:
                    out.contact[i, k] = 1.0

    # -- snapshots -----------------------------------------------------------------------------
    def _movable_joints(self, b: BuiltRobot) -> list[int]:
        c = self.client
        return [j for j in range(p.getNumJoints(b.body, physicsClientId=c))
                if p.getJointInfo(b.body, j, physicsClientId=c)[2] != p.JOINT_FIXED]

    def snapshot_robot(self, i: int) -> dict[str, Any]:
        c, b = self.client, self.built[i]
        pos, orn = p.getBasePositionAndOrientation(b.body, physicsClientId=c)
        lin, ang = p.getBaseVelocity(b.body, physicsClientId=c)
        joints = self._movable_joints(b)
        js = p.getJointStates(b.body, joints, physicsClientId=c) if joints else ()
        # the base's y relative to its lane: a batch cut into other shards puts the robot in another lane
        return {"base": np.array([pos[0], pos[1] - b.lane_y, pos[2], *orn, *lin, *ang], dtype=np.float64),
                "joints": np.array([[s[0], s[1]] for s in js], dtype=np.float64).reshape(len(joints), 2),
                "q": b.q.copy(), "qd": b.qd.copy(), "state_fresh": bool(b.state_fresh)}

    def restore_robot(self, i: int, state: dict[str, Any]) -> None:
        c, b = self.client, self.built[i]
        what = f"PyBullet robot {i} of the shard"
        joints = self._movable_joints(b)
        base, js = np.zeros(13), np.zeros((len(joints), 2))
        for target, key in ((base, "base"), (js, "joints"), (b.q, "q"), (b.qd, "qd")):
            restore_array(target, snapshot_part(state, key, np.ndarray, what), what)
        b.state_fresh = bool(snapshot_part(state, "state_fresh", bool, what))
        pos = [float(base[0]), float(base[1]) + b.lane_y, float(base[2])]
        p.resetBasePositionAndOrientation(b.body, pos, base[3:7].tolist(), physicsClientId=c)
        p.resetBaseVelocity(b.body, base[7:10].tolist(), base[10:13].tolist(), physicsClientId=c)
        for j, (q, qd) in zip(joints, js):
            p.resetJointState(b.body, j, float(q), float(qd), physicsClientId=c)

    def snapshot_shard(self) -> dict[str, Any] | None:
        with tempfile.TemporaryDirectory(prefix="coopt-pybullet-") as tmp:
            path = os.path.join(tmp, "world.bullet")
            p.saveBullet(path, physicsClientId=self.client)
            return {"world": np.fromfile(path, dtype=np.uint8)}

    def restore_shard(self, state: dict[str, Any]) -> None:
        world = snapshot_part(state, "world", np.ndarray, "a PyBullet shard")
        with tempfile.TemporaryDirectory(prefix="coopt-pybullet-") as tmp:
            path = os.path.join(tmp, "world.bullet")
            np.asarray(world, dtype=np.uint8).tofile(path)
            try:
                p.restoreState(fileName=path, physicsClientId=self.client)
            except p.error as exc:
                raise ConfigError(f"The snapshot of a PyBullet shard holds a world that does not restore: "
                                  f"{exc}") from None

    def render(self, i: int, width: int, height: int) -> np.ndarray:
        from coopt_pybullet.render import Viewer

        if self._viewer is None:
            self._viewer = Viewer()
        self._viewer.sync(self)
        b, c = self.built[i], self.client
        if b.has_base_link:  # the torso frame, not its centre of mass
            pos = p.multiplyTransforms(*p.getBasePositionAndOrientation(b.body, physicsClientId=c),
                                       *b.base_inertial_inv)[0]
        else:
            pos = p.getLinkState(b.body, b.torso_link, physicsClientId=c)[4]
        return self._viewer.frame(list(pos), width, height)

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        if self.client is not None and self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:
                pass
            self.client = -1
