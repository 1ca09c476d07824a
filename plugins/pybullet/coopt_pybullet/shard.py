"""The PyBullet engine part of the locomotion runner.

One DIRECT client per shard (per worker process); its ``k`` robots stand in parallel lanes of one
world (4 m apart along y, collision filters keep them from touching each other) and advance with a
single ``stepSimulation`` per control step (``numSubSteps = frame_skip``, as Roboschool). Robots are
built with ``createMultiBody`` (no files): masses, inertial frames and principal inertias are set to
the description's exactly, then joint limits and friction through ``changeDynamics``.

PyBullet's ``jointDamping`` is an explicit torque ``-c qdot`` per physics step, unstable once
``dt c / I > 2`` (a graph-grammar ball joint's roll hinge turns a thin limb, I ~ 6e-4 kg m^2,
against c = 1..3 at dt = 4.1 ms). It is kept where the joint's own link makes ``dt c / I`` small
(Roboschool's robots: unchanged); for the other joints each control step sets a zero-velocity motor whose
force is capped at ``c |qdot|`` (the joint's last measured speed): the solver applies that viscous
torque but never more than stops the joint, so damping dissipates and cannot diverge. Joint
stiffness and armature are not modelled in PyBullet (as in ``pybullet_envs``' MJCF loading).
Resetting with reset noise lifts a robot whose limbs were swung into the ground clear of it.
A new design removes the old body and builds the new one; the client is never reconnected.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
from coopt_robot.description import Joint, Link, RobotDescription
from coopt_robot.inertia import link_inertial, mat_to_quat, principal
from coopt_robot.locomotion import LocomotionTask, RigidShard, RobotState
from coopt_robot.terrain import Terrain

LANE = 4.0
"""Distance between robots of one shard along y (metres)."""
_GROUND_GROUP, _ROBOT_GROUP = 1, 2
EXPLICIT_DAMPING_LIMIT = 0.05
"""Largest ``dt c / I_own`` left to PyBullet's explicit joint damping. Explicit damping diverges above
2 for the effective inertia, which a floating robot's counter-rotating links make far smaller than
the joint's own link's ``I_own`` (grammar limbs diverge at 0.3; Roboschool's joints are below 0.035)."""


def _xyzw(q: tuple[float, ...] | np.ndarray) -> list[float]:
    return [float(q[1]), float(q[2]), float(q[3]), float(q[0])]


def _wxyz(q: tuple[float, ...]) -> tuple[float, float, float, float]:
    return (q[3], q[0], q[1], q[2])


class _Built:
    """Indices of one robot in the PyBullet world."""

    def __init__(self, robot: RobotDescription, body: int, lane_y: float, link_index: dict[str, int],
                 joint_index: dict[str, int], inertial_pos: np.ndarray, inertial_orn: list[float]) -> None:
        self.robot = robot
        self.body = body
        self.lane_y = lane_y
        self.torso_link = link_index[robot.root.name]
        self.joints = [joint_index[a.joint] for a in robot.actuators]
        self.gear = np.array([a.gear for a in robot.actuators])
        self.motor_damping = np.zeros(len(self.joints))
        """Viscous damping per actuated joint applied by the zero-velocity motor (0: none or explicit)."""
        self.damped = False
        self.qd = np.zeros(len(self.joints))
        """Joint speeds at the last read (the motor's force cap is ``motor_damping * |qd|``)."""
        self.links = [link_index[lk.name] for lk in robot.links() if link_index[lk.name] >= 0]
        self.has_base_link = link_index[robot.root.name] == -1
        self.root_joints = [joint_index[n] for n in ("rootx", "rootz", "rooty")] if robot.root_joint == "planar" else []
        self.foot_of_link = {link_index[f]: k for k, f in enumerate(robot.feet)}
        self.base_inertial = (inertial_pos.tolist(), inertial_orn)
        self.base_inertial_inv = p.invertTransform(*self.base_inertial)


class PybulletShard(RigidShard):
    """``k`` robots in one PyBullet DIRECT client.

    Args:
        solver_iterations: Constraint solver iterations (Roboschool: 5).
        limit_force: Largest force (torque) a joint limit may apply.
    """

    def __init__(self, solver_iterations: int = 5, limit_force: float = 1e4) -> None:
        self.client = p.connect(p.DIRECT)
        self.limit_force = limit_force
        self.solver_iterations = solver_iterations
        self.robots: list[RobotDescription] = []
        self.built: list[_Built] = []
        self._terrain: Terrain | None = None
        self._ground: list[int] = []
        self._dt = (0.0, 0)
        self._n_lanes = 0

    # -- world -------------------------------------------------------------------------------
    def _setup_world(self, terrain: Terrain, task: LocomotionTask, lanes: int) -> None:
        c = self.client
        same_terrain = (self._terrain is not None and terrain.key == self._terrain.key
                        and (terrain.kind == "plane" or lanes <= self._n_lanes))
        if same_terrain and self._dt == (task.timestep, task.frame_skip):
            return
        p.resetSimulation(physicsClientId=c)
        self.built = []
        p.setGravity(0, 0, -9.8, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=task.timestep * task.frame_skip,
                                    numSolverIterations=self.solver_iterations, numSubSteps=task.frame_skip,
                                    physicsClientId=c)
        self._ground = self._make_ground(terrain, lanes)
        for g in self._ground:
            p.setCollisionFilterGroupMask(g, -1, _GROUND_GROUP, 0xFFFF, physicsClientId=c)
            p.changeDynamics(g, -1, lateralFriction=terrain.friction, physicsClientId=c)
        self._terrain = terrain
        self._dt = (task.timestep, task.frame_skip)
        self._n_lanes = lanes

    def _make_ground(self, terrain: Terrain, lanes: int) -> list[int]:
        c = self.client
        if terrain.kind == "plane":
            normal = [-math.sin(terrain.slope), 0.0, math.cos(terrain.slope)]
            shape = p.createCollisionShape(p.GEOM_PLANE, planeNormal=normal, physicsClientId=c)
            return [p.createMultiBody(0, shape, physicsClientId=c)]
        assert terrain.heights is not None
        h = terrain.heights
        nx, ny = h.shape
        lo, hi = float(h.min()), float(h.max())
        bodies = []
        for lane in range(max(lanes, 1)):
            shape = p.createCollisionShape(
                p.GEOM_HEIGHTFIELD, meshScale=[terrain.resolution, terrain.resolution, 1.0],
                heightfieldData=h.T.reshape(-1).tolist(), numHeightfieldRows=nx, numHeightfieldColumns=ny,
                physicsClientId=c)
            cx, cy = terrain.center
            # PyBullet centres a height field between its lowest and highest point
            bodies.append(p.createMultiBody(0, shape, basePosition=[cx, cy + lane * LANE, (lo + hi) / 2],
                                            physicsClientId=c))
        return bodies

    # -- robots ------------------------------------------------------------------------------
    def _shapes(self, link: Link, frame: tuple | None = None) -> int:
        """The collision shape of a link; ``frame`` re-expresses it in another frame of the link."""
        c = self.client
        if not link.geoms:
            return -1
        types, radii, lengths, halfs, poss, orns = [], [], [], [], [], []
        for g in link.geoms:
            if g.type == "capsule":
                assert g.fromto is not None
                a, b = np.asarray(g.fromto[:3]), np.asarray(g.fromto[3:])
                from coopt_robot.inertia import axis_frame

                rot = axis_frame(b - a) if g.length > 1e-12 else np.eye(3)
                types.append(p.GEOM_CAPSULE)
                radii.append(g.radius)
                lengths.append(g.length)
                halfs.append([0, 0, 0])
                poss.append(((a + b) / 2).tolist())
                orns.append(_xyzw(mat_to_quat(rot)))
            elif g.type == "sphere":
                types.append(p.GEOM_SPHERE)
                radii.append(g.radius)
                lengths.append(0.0)
                halfs.append([0, 0, 0])
                poss.append(list(g.pos))
                orns.append([0, 0, 0, 1])
            else:
                types.append(p.GEOM_BOX)
                radii.append(0.0)
                lengths.append(0.0)
                halfs.append(list(g.size))
                poss.append(list(g.pos))
                orns.append(_xyzw(g.quat))
        if frame is not None:
            moved = [p.multiplyTransforms(frame[0], frame[1], x, o) for x, o in zip(poss, orns)]
            poss, orns = [list(m[0]) for m in moved], [list(m[1]) for m in moved]
        if len(types) == 1:  # a compound shape costs far more to build than a single one
            return p.createCollisionShape(types[0], radius=radii[0], height=lengths[0], halfExtents=halfs[0],
                                          collisionFramePosition=poss[0], collisionFrameOrientation=orns[0],
                                          physicsClientId=c)
        return p.createCollisionShapeArray(shapeTypes=types, radii=radii, lengths=lengths, halfExtents=halfs,
                                           collisionFramePositions=poss, collisionFrameOrientations=orns,
                                           physicsClientId=c)

    def _create(self, robot: RobotDescription, lane_y: float) -> _Built:
        c = self.client
        links = robot.links()
        parents = robot.parents()
        masses, shapes, positions, orientations, ipos, iorn, parent_idx, jtypes, axes = ([] for _ in range(9))
        inertias = []
        link_index: dict[str, int] = {}
        joint_index: dict[str, int] = {}
        joint_specs = []  # (link index, Joint)
        link_by_index: dict[int, Link] = {}

        def inertial(link: Link) -> tuple[float, list[float], list[float], np.ndarray]:
            m, com, inertia = link_inertial(link)
            vals, vecs = principal(inertia)
            return m, com.tolist(), _xyzw(mat_to_quat(vecs)), vals

        def add_link(name: str, parent: int, pos: object, orn: object, jtype: int, axis: object,
                     link: Link | None) -> int:
            if link is None:
                m, com, qi, vals = 0.0, [0, 0, 0], [0, 0, 0, 1], np.zeros(3)
                shape = -1
            else:
                m, com, qi, vals = inertial(link)
                shape = self._shapes(link)
            masses.append(m)
            shapes.append(shape)
            positions.append(list(pos))  # type: ignore[arg-type]
            orientations.append(list(orn))  # type: ignore[arg-type]
            ipos.append(com)
            iorn.append(qi)
            parent_idx.append(parent + 1)  # createMultiBody counts the base as 0
            jtypes.append(jtype)
            axes.append(list(axis))  # type: ignore[arg-type]
            inertias.append(vals)
            return len(masses) - 1

        root = robot.root
        base_pos = [robot.spawn_pos[0], robot.spawn_pos[1] + lane_y, robot.spawn_pos[2]]
        if robot.root_joint == "planar":
            bm, bcom, bq, bvals, bshape = 0.0, [0, 0, 0], [0, 0, 0, 1], np.zeros(3), -1
            ix = add_link("planar_x", -1, (0, 0, 0), (0, 0, 0, 1), p.JOINT_PRISMATIC, (1, 0, 0), None)
            iz = add_link("planar_z", ix, (0, 0, 0), (0, 0, 0, 1), p.JOINT_PRISMATIC, (0, 0, 1), None)
            it = add_link(root.name, iz, (0, 0, 0), (0, 0, 0, 1), p.JOINT_REVOLUTE, (0, 1, 0), root)
            joint_index.update(rootx=ix, rootz=iz, rooty=it)
            link_index[root.name] = it
        else:
            # PyBullet builds a base with a rotated inertial frame slowly (~3 ms), so the base is
            # given in its principal inertial frame and its shapes and children are moved into it
            bm, bcom, bq, bvals = inertial(root)
            to_inertial = p.invertTransform(bcom, bq)
            bshape = self._shapes(root, to_inertial)
            link_index[root.name] = -1
        for lk in links[1:]:
            parent = link_index[parents[lk.name]]  # type: ignore[index]
            j = lk.joint
            if j is None:
                jt, axis = p.JOINT_FIXED, (0, 0, 1)
            else:
                jt = p.JOINT_REVOLUTE if j.type == "hinge" else p.JOINT_PRISMATIC
                axis = tuple(np.asarray(j.axis) / np.linalg.norm(j.axis))
            lpos, lorn = lk.pos, _xyzw(lk.quat)
            if parent == -1 and robot.root_joint != "planar":
                lpos, lorn = p.multiplyTransforms(to_inertial[0], to_inertial[1], lpos, lorn)
            idx = add_link(lk.name, parent, lpos, lorn, jt, axis, lk)
            link_by_index[idx] = lk
            link_index[lk.name] = idx
            if j is not None:
                joint_index[j.name] = idx
                joint_specs.append((idx, j))
        if robot.root_joint == "planar":
            base_orn, b_ipos, b_iorn = _xyzw(robot.spawn_quat), bcom, bq
        else:
            base_pos, base_orn = p.multiplyTransforms(base_pos, _xyzw(robot.spawn_quat), bcom, bq)
            b_ipos, b_iorn = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]
        body = p.createMultiBody(
            baseMass=bm, baseCollisionShapeIndex=bshape, basePosition=base_pos,
            baseOrientation=base_orn, baseInertialFramePosition=b_ipos,
            baseInertialFrameOrientation=b_iorn, linkMasses=masses, linkCollisionShapeIndices=shapes,
            linkVisualShapeIndices=[-1] * len(masses), linkPositions=positions, linkOrientations=orientations,
            linkInertialFramePositions=ipos, linkInertialFrameOrientations=iorn, linkParentIndices=parent_idx,
            linkJointTypes=jtypes, linkJointAxis=axes, useMaximalCoordinates=False,
            physicsClientId=c)
        if body < 0:
            from coopt_core.errors import InvalidDesignError

            raise InvalidDesignError(f"PyBullet cannot build robot '{robot.name}'.")
        # one changeDynamics per link: exact principal inertias (createMultiBody would derive them
        # from the shapes), friction, no velocity damping, the joint's limits and (explicit) damping
        friction = {link_index[lk.name]: max(g.friction for g in lk.geoms) for lk in links if lk.geoms}
        joint_of = dict(joint_specs)
        actuated = {a.joint for a in robot.actuators}
        implicit = {li: j.name in actuated and self._needs_implicit_damping(link_by_index[li], j)
                    for li, j in joint_specs}
        for li in [-1, *range(len(masses))]:
            p.setCollisionFilterGroupMask(body, li, _ROBOT_GROUP, _GROUND_GROUP, physicsClientId=c)
            kw: dict = {}
            if li == -1:
                kw.update(linearDamping=0.0, angularDamping=0.0)
                if robot.root_joint != "planar":
                    kw["localInertiaDiagonal"] = np.maximum(bvals, 1e-12).tolist()
            elif masses[li] > 0:
                kw["localInertiaDiagonal"] = np.maximum(inertias[li], 1e-12).tolist()
            if li in friction:
                kw["lateralFriction"] = friction[li]
            j = joint_of.get(li)
            if j is not None:
                if not implicit[li]:
                    kw["jointDamping"] = j.damping
                if j.range is not None:
                    kw.update(jointLowerLimit=j.range[0], jointUpperLimit=j.range[1], jointLimitForce=self.limit_force)
            if kw:
                p.changeDynamics(body, li, physicsClientId=c, **kw)
        all_joints = list(range(len(masses)))
        p.setJointMotorControlArray(body, all_joints, p.VELOCITY_CONTROL, forces=[0.0] * len(all_joints),
                                    physicsClientId=c)
        built = _Built(robot, body, lane_y, link_index, joint_index, np.asarray(bcom), bq)
        # the motor damps only the joints PyBullet's explicit damping cannot
        built.motor_damping = np.array([joint_of[joint_index[a.joint]].damping if implicit[joint_index[a.joint]]
                                        else 0.0 for a in robot.actuators], dtype=np.float64)
        built.damped = bool(np.any(built.motor_damping > 0))
        return built

    def _needs_implicit_damping(self, link: Link, joint: Joint) -> bool:
        """Whether PyBullet's explicit damping of ``joint`` could diverge at the physics step.

        The bound uses the joint's own link's inertia about the joint axis (a lower bound of the
        inertia the joint moves, descendants ignored), so doubtful joints go to the implicit motor.
        """
        if joint.damping <= 0.0:
            return False
        if joint.type != "hinge":
            return True
        m, com, inertia = link_inertial(link)
        axis = np.asarray(joint.axis, dtype=np.float64)
        axis = axis / np.linalg.norm(axis)
        r = np.asarray(com, dtype=np.float64)
        about_joint = np.asarray(inertia) + m * (r @ r * np.eye(3) - np.outer(r, r))
        moment = float(axis @ about_joint @ axis)
        return self._dt[0] * joint.damping / max(moment, 1e-12) > EXPLICIT_DAMPING_LIMIT

    def build(self, robots: list[RobotDescription], terrain: Terrain, task: LocomotionTask) -> None:
        self._setup_world(terrain, task, len(robots))
        for b in self.built:
            p.removeBody(b.body, physicsClientId=self.client)
        self.robots = list(robots)
        self.built = [self._create(r, i * LANE) for i, r in enumerate(robots)]
        self._robot_of_body = {b.body: i for i, b in enumerate(self.built)}
        self._ground_set = set(self._ground)

    # -- episode -----------------------------------------------------------------------------
    def set_state(self, i: int, root_pos: np.ndarray, q: np.ndarray) -> None:
        c, b, r = self.client, self.built[i], self.robots[i]
        if r.root_joint == "planar":
            for jidx, val in zip(b.root_joints, (root_pos[0] - r.spawn_pos[0], root_pos[2] - r.spawn_pos[2], 0.0)):
                p.resetJointState(b.body, jidx, val, 0.0, physicsClientId=c)
        else:
            frame = ([root_pos[0], root_pos[1] + b.lane_y, root_pos[2]], _xyzw(r.spawn_quat))
            com = p.multiplyTransforms(*frame, *b.base_inertial)
            p.resetBasePositionAndOrientation(b.body, com[0], com[1], physicsClientId=c)
            p.resetBaseVelocity(b.body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for jidx, val in zip(b.joints, q):
            p.resetJointState(b.body, jidx, float(val), 0.0, physicsClientId=c)
        b.qd = np.zeros(len(b.joints))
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

    def _penetration(self, b: _Built) -> float:
        """How far robot ``b``'s lowest collision box reaches below the ground under it (0 if clear)."""
        c, terrain = self.client, self._terrain
        assert terrain is not None
        lows = [p.getAABB(b.body, li, physicsClientId=c) for li in ([-1] if b.has_base_link else []) + b.links]
        lo = np.array([a[0] for a in lows])
        hi = np.array([a[1] for a in lows])
        ground = terrain.height(0.5 * (lo[:, 0] + hi[:, 0]), 0.5 * (lo[:, 1] + hi[:, 1]) - b.lane_y)
        return float(max(0.0, np.max(ground - lo[:, 2])))

    def step(self, actions: np.ndarray) -> None:
        c = self.client
        for i, b in enumerate(self.built):
            n = len(b.joints)
            if b.damped:
                p.setJointMotorControlArray(b.body, b.joints, p.VELOCITY_CONTROL, targetVelocities=[0.0] * n,
                                            forces=(b.motor_damping * np.abs(b.qd)).tolist(), physicsClientId=c)
            p.setJointMotorControlArray(b.body, b.joints, p.TORQUE_CONTROL,
                                        forces=(b.gear * actions[i, :n]).tolist(), physicsClientId=c)
        p.stepSimulation(physicsClientId=c)

    def read(self, out: RobotState) -> None:
        c = self.client
        for i, b in enumerate(self.built):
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
            out.torso_pos[i] = (fpos[0], fpos[1] - b.lane_y, fpos[2])
            out.torso_quat[i] = (forn[3], forn[0], forn[1], forn[2])
            out.torso_vel[i] = vel
            for st in p.getLinkStates(b.body, b.links, physicsClientId=c):
                sx += st[4][0]
                sy += st[4][1]
                count += 1
            out.link_xy[i] = (sx / count, sy / count - b.lane_y)
            js = p.getJointStates(b.body, b.joints, physicsClientId=c)
            n = len(js)
            out.q[i, :n] = [s[0] for s in js]
            out.qd[i, :n] = b.qd = np.array([s[1] for s in js])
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

    def render(self, i: int, width: int, height: int) -> np.ndarray:
        c, b = self.client, self.built[i]
        st = RobotState.zeros(len(self.built), max(len(x.joints) for x in self.built), 0)
        self.read(st)
        target = [st.torso_pos[i, 0], st.torso_pos[i, 1] + b.lane_y, st.torso_pos[i, 2]]
        view = p.computeViewMatrixFromYawPitchRoll(target, 3.0, 0.0, -15.0, 0.0, 2, physicsClientId=c)
        proj = p.computeProjectionMatrixFOV(60.0, width / height, 0.05, 100.0, physicsClientId=c)
        img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=c)
        rgba = np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)
        return rgba[:, :, :3].copy()

    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:
                pass
            self.client = -1
