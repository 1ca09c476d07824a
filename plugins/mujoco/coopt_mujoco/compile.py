"""Compile a :class:`~coopt_robot.description.RobotDescription` into a MuJoCo model through ``MjSpec``.

The spec is built element by element (no XML); a :class:`SpecCache` keeps one spec per robot
*topology* (same links, joints, geoms and actuators), so a new design of a known topology only
rewrites numbers and recompiles (well under a millisecond). Masses and inertias are set explicitly
from :mod:`coopt_robot.inertia`, exactly as in the exported MJCF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, NoReturn

import mujoco
import numpy as np
from coopt_robot.description import Link, RobotDescription
from coopt_robot.inertia import link_inertial
from coopt_robot.mjcf import PhysicsOptions
from coopt_robot.terrain import Terrain, level

from coopt_core.errors import InvalidDesignError

_GEOM = {"capsule": mujoco.mjtGeom.mjGEOM_CAPSULE, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
         "box": mujoco.mjtGeom.mjGEOM_BOX}
_JOINT = {"hinge": mujoco.mjtJoint.mjJNT_HINGE, "slide": mujoco.mjtJoint.mjJNT_SLIDE}


@dataclass
class CompiledRobot:
    """A MuJoCo model of one robot plus the indices used to read its state.

    Attributes:
        robot: The description it was built from.
        model: The model.
        data: Its data.
        torso: Body id of the root link.
        root_qadr: qpos address of the root joint (-1 for a fixed root).
        root_dadr: qvel address of the root joint.
        qadr: qpos addresses of the actuated joints (action order).
        dadr: qvel addresses of the actuated joints.
        link_bodies: Body ids of all description links.
        foot_of_geom: For each geom, the index of the foot it belongs to, or -1.
        floor: Geom id of the ground.
        link_sensors: sensordata addresses of the link frame positions, ``(n_links, 3)``.
        quat_sensor: sensordata address of the torso orientation (4 values).
        touch_sensors: sensordata address of each touch sensor.
        touch_foot: the foot index of each touch sensor.
    """

    robot: RobotDescription
    model: mujoco.MjModel
    data: mujoco.MjData
    torso: int
    root_qadr: int
    root_dadr: int
    qadr: np.ndarray
    dadr: np.ndarray
    link_bodies: np.ndarray
    foot_of_geom: np.ndarray
    floor: int
    link_sensors: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    quat_sensor: int = -1
    touch_sensors: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    touch_foot: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def topology(robot: RobotDescription, links: list[Link] | None = None) -> tuple:
    """A key that is equal for robots whose specs differ only in numbers (``links``: ``robot.links()``)."""
    links = tuple(
        (lk.name, None if lk.joint is None else (lk.joint.name, lk.joint.type, lk.joint.range is None),
         tuple(g.type for g in lk.geoms), len(lk.children))
        for lk in (robot.links() if links is None else links)
    )
    return (robot.root_joint, robot.self_collision, links, tuple(a.joint for a in robot.actuators))


@dataclass
class _Handles:
    spec: mujoco.MjSpec
    bodies: list[Any] = field(default_factory=list)
    geoms: list[list[Any]] = field(default_factory=list)
    joints: list[Any] = field(default_factory=list)
    actuators: list[Any] = field(default_factory=list)
    sites: list[tuple[int, list[Any]]] = field(default_factory=list)  # (link index, touch sites of its geoms)
    index: CompiledRobot | None = None  # ids are the same for every model of one topology


def _add_terrain(spec: mujoco.MjSpec, terrain: Terrain, visual: bool) -> None:
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.contype = 1
    floor.conaffinity = 1
    floor.condim = 3
    floor.friction = [terrain.friction, 0.1, 0.1]
    if visual:
        tex = spec.add_texture()
        tex.name = "grid"
        tex.type = mujoco.mjtTexture.mjTEXTURE_2D
        tex.builtin = mujoco.mjtBuiltin.mjBUILTIN_CHECKER
        tex.width = tex.height = 64
        tex.rgb1 = [0.2, 0.3, 0.4]
        tex.rgb2 = [0.3, 0.4, 0.5]
        mat = spec.add_material()
        mat.name = "grid"
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
        mat.texrepeat = [1, 1]
        mat.texuniform = True
        floor.material = "grid"
    else:
        floor.rgba = [0.3, 0.4, 0.5, 1.0]
    if terrain.kind == "plane":
        floor.type = mujoco.mjtGeom.mjGEOM_PLANE
        floor.size = [0, 0, 0.05]
        half = -terrain.slope / 2
        floor.quat = [math.cos(half), 0.0, math.sin(half), 0.0]
        return
    elevation, lo, span = terrain.mujoco_hfield()
    lx, ly = terrain.extent
    hf = spec.add_hfield()
    hf.name = "terrain"
    hf.nrow, hf.ncol = elevation.shape
    hf.size = [lx / 2, ly / 2, span, 0.1]
    hf.userdata = elevation.reshape(-1).astype(np.float32).tolist()
    floor.type = mujoco.mjtGeom.mjGEOM_HFIELD
    floor.hfieldname = "terrain"
    cx, cy = terrain.center
    floor.pos = [cx, cy, lo]


def _create(robot: RobotDescription, terrain: Terrain, opts: PhysicsOptions, visual: bool) -> _Handles:
    spec = mujoco.MjSpec()
    spec.modelname = robot.name
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = opts.timestep
    spec.option.gravity = [0, 0, -opts.gravity]
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{opts.integrator.upper()}")
    spec.option.iterations = opts.iterations
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    _add_terrain(spec, terrain, visual)
    handles = _Handles(spec)
    parents: dict[str, Any] = {}
    handles_order = list(robot.root.walk())
    for parent, link in handles_order:
        pbody = spec.worldbody if parent is None else parents[parent.name]
        body = pbody.add_body()
        body.name = link.name
        parents[link.name] = body
        handles.bodies.append(body)
        if parent is None:
            if robot.root_joint == "free":
                j = body.add_freejoint()
                j.name = "root"
            elif robot.root_joint == "planar":
                for name, jt, axis in (("rootx", "slide", (1, 0, 0)), ("rootz", "slide", (0, 0, 1)),
                                       ("rooty", "hinge", (0, 1, 0))):
                    j = body.add_joint()
                    j.name, j.type, j.axis = name, _JOINT[jt], list(axis)
                    j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
            handles.joints.append(None)
        elif link.joint is not None:
            j = body.add_joint()
            j.name = link.joint.name
            j.type = _JOINT[link.joint.type]
            handles.joints.append(j)
        else:
            handles.joints.append(None)
        gl = []
        for k, g in enumerate(link.geoms):
            geom = body.add_geom()
            geom.name = g.name or f"{link.name}_geom{k}"
            geom.type = _GEOM[g.type]
            geom.contype = 1
            geom.conaffinity = 1 if robot.self_collision else 0
            geom.condim = opts.condim
            gl.append(geom)
        handles.geoms.append(gl)
    # sensors read by the locomotion shards (the same for the loop and the rollout engines):
    # link frame positions, torso orientation, and one touch sensor per foot geom
    links = [link for _, link in handles_order]
    for link in links:
        sen = spec.add_sensor()
        sen.name = f"pos_{link.name}"
        sen.type = mujoco.mjtSensor.mjSENS_FRAMEPOS
        sen.objtype = mujoco.mjtObj.mjOBJ_XBODY
        sen.objname = link.name
    sen = spec.add_sensor()
    sen.name = "torso_quat"
    sen.type = mujoco.mjtSensor.mjSENS_FRAMEQUAT
    sen.objtype = mujoco.mjtObj.mjOBJ_XBODY
    sen.objname = robot.root.name
    feet = set(robot.feet)
    for i, link in enumerate(links):
        if link.name not in feet:
            continue
        sites = []
        for k, g in enumerate(link.geoms):
            site = handles.bodies[i].add_site()
            site.name = f"touch_{link.name}_{k}"
            site.type = _GEOM[g.type]
            site.group = 5
            sites.append(site)
            sen = spec.add_sensor()
            sen.name = site.name
            sen.type = mujoco.mjtSensor.mjSENS_TOUCH
            sen.objtype = mujoco.mjtObj.mjOBJ_SITE
            sen.objname = site.name
        handles.sites.append((i, sites))
    for a in robot.actuators:
        act = spec.add_actuator()
        act.name = a.name or a.joint
        act.target = a.joint
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        handles.actuators.append(act)
    return handles


def _fill_body(body: Any, link: Link, root: bool, robot: RobotDescription) -> None:
    body.pos = list(robot.spawn_pos) if root else list(link.pos)
    body.quat = list(robot.spawn_quat) if root else list(link.quat)
    mass, com, inertia = link_inertial(link)
    body.explicitinertial = True
    body.mass = max(mass, 1e-9)
    body.ipos = com.tolist()
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    body.iquat = [1.0, 0.0, 0.0, 0.0]


def _fill(h: _Handles, robot: RobotDescription, links: list[Link]) -> None:
    for i, link in enumerate(links):
        _fill_body(h.bodies[i], link, i == 0, robot)
        j, jd = h.joints[i], link.joint
        if j is not None and jd is not None:
            norm = math.sqrt(sum(x * x for x in jd.axis))
            j.axis = [x / norm for x in jd.axis]
            j.damping = [jd.damping, 0.0, 0.0]
            j.stiffness = [jd.stiffness, 0.0, 0.0]
            j.armature = jd.armature
            if jd.range is None:
                j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
            else:
                j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                j.range = list(jd.range)
        for geom, g in zip(h.geoms[i], link.geoms):
            geom.friction = [g.friction, 0.1, 0.1]
            geom.rgba = list(g.rgba)
            if g.type == "capsule":
                geom.fromto = list(g.fromto)  # type: ignore[arg-type]
                geom.size = [g.size[0], 0.0, 0.0]
            elif g.type == "sphere":
                geom.pos = list(g.pos)
                geom.size = [g.size[0], 0.0, 0.0]
            else:
                geom.pos = list(g.pos)
                geom.quat = list(g.quat)
                geom.size = list(g.size)
    for i, sites in h.sites:
        for site, g in zip(sites, links[i].geoms):
            _fill_site(site, g)
    for act, a in zip(h.actuators, robot.actuators):
        act.gear = [a.gear, 0, 0, 0, 0, 0]
        act.ctrlrange = list(a.ctrl_range)


TOUCH_MARGIN = 0.01
"""Touch sites are this much larger than their foot geoms, so resting contacts fall inside them."""


def _fill_site(site: Any, g: Any) -> None:
    if g.type == "capsule":
        site.fromto = list(g.fromto)
        site.size = [g.size[0] + TOUCH_MARGIN, 0.0, 0.0]
    elif g.type == "sphere":
        site.pos = list(g.pos)
        site.size = [g.size[0] + TOUCH_MARGIN, 0.0, 0.0]
    else:
        site.pos = list(g.pos)
        site.quat = list(g.quat)
        site.size = [x + TOUCH_MARGIN for x in g.size]


class SpecCache:
    """Builds MuJoCo models, reusing one ``MjSpec`` per (robot topology, terrain, options).

    Args:
        visual: Add a textured floor and a light (for rendering); off for training speed.
        max_entries: Number of topologies kept.
    """

    def __init__(self, visual: bool = False, max_entries: int = 16) -> None:
        self.visual = visual
        self.max_entries = max_entries
        self._specs: dict[tuple, _Handles] = {}

    def compile(self, robot: RobotDescription, terrain: Terrain | None = None,
                options: PhysicsOptions | None = None) -> CompiledRobot:
        """Build the model and data of ``robot`` on ``terrain``.

        Raises:
            InvalidDesignError: if MuJoCo rejects the model or it holds non-finite numbers (naming
                the bad element where the description's validation finds it).
        """
        terrain = terrain or level()
        opts = options or PhysicsOptions()
        links = robot.links()
        key = (topology(robot, links), terrain.key, opts)
        h = self._specs.get(key)
        try:
            if h is None:
                h = _create(robot, terrain, opts, self.visual)
                if len(self._specs) >= self.max_entries:
                    self._specs.pop(next(iter(self._specs)))
                self._specs[key] = h
            _fill(h, robot, links)
            model = h.spec.compile()
        except Exception as exc:  # noqa: BLE001 - re-raised as a design error below
            self._specs.pop(key, None)
            _reject(robot, f"MuJoCo cannot compile robot '{robot.name}': {exc}")
        if not all(np.isfinite(getattr(model, f)).all() for f in _FINITE_FIELDS):
            _reject(robot, f"Robot '{robot.name}' has non-finite numbers (positions, sizes, masses or joint "
                           "parameters); MuJoCo's model would diverge.")
        data = mujoco.MjData(model)
        if h.index is None:
            h.index = index_robot(robot, model, data)
            return h.index
        return replace(h.index, robot=robot, model=model, data=data)


_FINITE_FIELDS = ("body_pos", "body_quat", "body_mass", "body_inertia", "body_ipos", "geom_size", "geom_pos",
                  "geom_quat", "geom_friction", "jnt_axis", "jnt_range", "dof_damping", "dof_armature",
                  "jnt_stiffness", "actuator_gear", "actuator_ctrlrange")


def _reject(robot: RobotDescription, message: str) -> NoReturn:
    """Raise the clearest error for a robot MuJoCo rejects.

    Descriptions from design spaces are validated when they are made, so compiling does not validate
    them again; only when MuJoCo (or the finiteness check) rejects one does its own validation run,
    to name the bad element.
    """
    robot.validate()
    raise InvalidDesignError(message) from None


_DEFAULT_CACHE = SpecCache()


def compile_robot(robot: RobotDescription, terrain: Terrain | None = None,
                  options: PhysicsOptions | None = None, visual: bool = False) -> CompiledRobot:
    """Build the MuJoCo model and data of ``robot`` (module-level spec cache)."""
    if visual:
        return SpecCache(visual=True).compile(robot, terrain, options)
    return _DEFAULT_CACHE.compile(robot, terrain, options)


def index_robot(robot: RobotDescription, model: mujoco.MjModel, data: mujoco.MjData) -> CompiledRobot:
    """Collect the state indices of ``robot`` in a compiled ``model``."""

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def bid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    torso = bid(robot.root.name)
    if robot.root_joint in ("free", "planar"):
        j = jid("root" if robot.root_joint == "free" else "rootx")
        root_qadr, root_dadr = int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
    else:
        root_qadr = root_dadr = -1
    act_joints = [jid(a.joint) for a in robot.actuators]
    feet = {bid(f): k for k, f in enumerate(robot.feet)}

    def sadr(name: str) -> int:
        return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])

    links = robot.links()
    by_name = {lk.name: lk for lk in links}
    link_sensors = np.array([[sadr(f"pos_{lk.name}") + k for k in range(3)] for lk in links], dtype=np.int64)
    touch, touch_foot = [], []
    for k, foot in enumerate(robot.feet):
        for g in range(len(by_name[foot].geoms)):
            touch.append(sadr(f"touch_{foot}_{g}"))
            touch_foot.append(k)
    return CompiledRobot(
        robot=robot, model=model, data=data, torso=torso, root_qadr=root_qadr, root_dadr=root_dadr,
        qadr=model.jnt_qposadr[act_joints].astype(np.int64),
        dadr=model.jnt_dofadr[act_joints].astype(np.int64),
        link_bodies=np.array([bid(link.name) for link in links], dtype=np.int64),
        foot_of_geom=np.array([feet.get(int(b), -1) for b in model.geom_bodyid], dtype=np.int64),
        floor=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor"),
        link_sensors=link_sensors, quat_sensor=sadr("torso_quat"),
        touch_sensors=np.array(touch, dtype=np.int64), touch_foot=np.array(touch_foot, dtype=np.int64),
    )
