"""Export a :class:`~coopt_robot.description.RobotDescription` (and a terrain) to MJCF.

Masses and inertias are written explicitly (``<inertial>``) from :mod:`coopt_robot.inertia`, so
MuJoCo, PyBullet's MJCF loader and the description agree exactly. Angles are in radians.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from coopt_robot.description import Link, RobotDescription
from coopt_robot.inertia import link_inertial
from coopt_robot.terrain import Terrain, level


def _f(values: object) -> str:
    arr = np.atleast_1d(np.asarray(values, dtype=np.float64))
    return " ".join(f"{v:.9g}" for v in arr)


@dataclass(frozen=True)
class PhysicsOptions:
    """Simulation settings written into the MJCF ``<option>``.

    Attributes:
        timestep: Physics step in seconds (Roboschool: 0.0165 / 4).
        gravity: Gravitational acceleration (positive, along -z).
        integrator: MuJoCo integrator name.
        condim: Contact dimensionality of the robot's geoms.
        iterations: Constraint solver iterations.
    """

    timestep: float = 0.0165 / 4
    gravity: float = 9.8
    integrator: str = "Euler"
    condim: int = 3
    iterations: int = 50


def _geom_element(parent: ET.Element, g, name: str, condim: int) -> None:
    attrs = {
        "name": name,
        "type": g.type,
        "friction": f"{g.friction:.9g} 0.1 0.1",
        "rgba": _f(g.rgba),
        "contype": "1",
        "conaffinity": "0",
        "condim": str(condim),
        # inertia comes from <inertial>; the geom's own mass is ignored (but must be consistent)
        "density": "0",
    }
    if g.type == "capsule":
        attrs["fromto"] = _f(g.fromto)
        attrs["size"] = _f(g.size[0])
    elif g.type == "sphere":
        attrs["pos"] = _f(g.pos)
        attrs["size"] = _f(g.size[0])
    else:
        attrs["pos"] = _f(g.pos)
        attrs["quat"] = _f(g.quat)
        attrs["size"] = _f(g.size)
    ET.SubElement(parent, "geom", attrs)


def _inertial_element(parent: ET.Element, link: Link) -> None:
    mass, com, inertia = link_inertial(link)
    if mass <= 0:
        return
    i = inertia
    ET.SubElement(
        parent,
        "inertial",
        {"pos": _f(com), "mass": f"{mass:.12g}",
         "fullinertia": _f([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])},
    )


def _body(parent: ET.Element, link: Link, robot: RobotDescription, root: bool, opts: PhysicsOptions,
          explicit_inertia: bool) -> None:
    attrs = {"name": link.name}
    if root:
        attrs["pos"] = _f(robot.spawn_pos)
        attrs["quat"] = _f(robot.spawn_quat)
    else:
        attrs["pos"] = _f(link.pos)
        attrs["quat"] = _f(link.quat)
    body = ET.SubElement(parent, "body", attrs)
    if root:
        if robot.root_joint == "free":
            ET.SubElement(body, "freejoint", {"name": "root"})
        elif robot.root_joint == "planar":
            ET.SubElement(body, "joint", {"name": "rootx", "type": "slide", "axis": "1 0 0", "limited": "false"})
            ET.SubElement(body, "joint", {"name": "rootz", "type": "slide", "axis": "0 0 1", "limited": "false"})
            ET.SubElement(body, "joint", {"name": "rooty", "type": "hinge", "axis": "0 1 0", "limited": "false"})
    elif link.joint is not None:
        j = link.joint
        jattrs = {
            "name": j.name,
            "type": j.type,
            "axis": _f(np.asarray(j.axis) / np.linalg.norm(j.axis)),
            "damping": f"{j.damping:.9g}",
            "stiffness": f"{j.stiffness:.9g}",
            "armature": f"{j.armature:.9g}",
            "limited": "false" if j.range is None else "true",
        }
        if j.range is not None:
            jattrs["range"] = _f(j.range)
        ET.SubElement(body, "joint", jattrs)
    if explicit_inertia:
        _inertial_element(body, link)
    for k, g in enumerate(link.geoms):
        name = g.name or f"{link.name}_geom{k}"
        if explicit_inertia:
            _geom_element(body, g, name, opts.condim)
        else:  # let MuJoCo derive the inertia from the geoms (used to cross-check our formulas)
            _geom_element_density(body, g, name, opts.condim)
    for child in link.children:
        _body(body, child, robot, False, opts, explicit_inertia)


def _geom_element_density(parent: ET.Element, g, name: str, condim: int) -> None:
    _geom_element(parent, g, name, condim)
    el = parent.findall("geom")[-1]
    if g.mass is not None:
        el.set("mass", f"{g.mass:.12g}")
        del el.attrib["density"]
    else:
        el.set("density", f"{g.density:.12g}")


def terrain_elements(world: ET.Element, asset: ET.Element, terrain: Terrain) -> None:
    """Add the ground geom (plane or height field) of ``terrain`` to an MJCF worldbody/asset."""
    common = {"name": "floor", "contype": "1", "conaffinity": "1", "condim": "3",
              "friction": f"{terrain.friction:.9g} 0.1 0.1", "material": "grid"}
    if terrain.kind == "plane":
        # rotating about y by -slope makes the surface rise along +x
        half = -terrain.slope / 2
        quat = (math.cos(half), 0.0, math.sin(half), 0.0)
        ET.SubElement(world, "geom", {**common, "type": "plane", "size": "0 0 0.05", "quat": _f(quat)})
        return
    elevation, lo, span = terrain.mujoco_hfield()
    lx, ly = terrain.extent
    ny, nx = elevation.shape
    ET.SubElement(
        asset,
        "hfield",
        {"name": "terrain", "nrow": str(ny), "ncol": str(nx),
         "size": f"{lx / 2:.9g} {ly / 2:.9g} {span:.9g} 0.1",
         "elevation": " ".join(f"{v:.6g}" for v in elevation.reshape(-1))},
    )
    cx, cy = terrain.center
    ET.SubElement(world, "geom", {**common, "type": "hfield", "hfield": "terrain", "pos": _f((cx, cy, lo))})


def to_mjcf(
    robot: RobotDescription,
    terrain: Terrain | None = None,
    options: PhysicsOptions | None = None,
    explicit_inertia: bool = True,
    floor: bool = True,
) -> str:
    """MJCF text for ``robot`` standing on ``terrain``.

    Args:
        robot: The robot.
        terrain: The ground; a level plane when None.
        options: Physics settings; Roboschool's when None.
        explicit_inertia: Write ``<inertial>`` elements (True) or let MuJoCo derive mass and
            inertia from the geoms' densities (False, for cross-checks).
        floor: Include the ground.

    Returns:
        The XML text; load it with ``mujoco.MjModel.from_xml_string``.
    """
    robot.validate()
    opts = options or PhysicsOptions()
    root = ET.Element("mujoco", {"model": robot.name})
    ET.SubElement(root, "compiler", {"angle": "radian", "inertiafromgeom": "auto" if explicit_inertia else "true"})
    ET.SubElement(root, "option", {"timestep": f"{opts.timestep:.9g}", "gravity": f"0 0 {-opts.gravity:.9g}",
                                   "integrator": opts.integrator, "iterations": str(opts.iterations)})
    ET.SubElement(root, "size", {"memory": "4M"})
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "headlight", {"ambient": "0.4 0.4 0.4", "diffuse": "0.6 0.6 0.6"})
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", {"name": "grid", "type": "2d", "builtin": "checker", "width": "64",
                                     "height": "64", "rgb1": ".2 .3 .4", "rgb2": ".3 .4 .5"})
    ET.SubElement(asset, "material", {"name": "grid", "texture": "grid", "texrepeat": "1 1", "texuniform": "true"})
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", {"pos": "0 0 6", "dir": "0 0 -1", "directional": "true"})
    if floor:
        terrain_elements(world, asset, terrain or level())
    _body(world, robot.root, robot, True, opts, explicit_inertia)
    if robot.actuators:
        act = ET.SubElement(root, "actuator")
        for a in robot.actuators:
            ET.SubElement(act, "motor", {"name": a.name or a.joint, "joint": a.joint, "gear": f"{a.gear:.9g}",
                                         "ctrllimited": "true", "ctrlrange": _f(a.ctrl_range)})
    if robot.self_collision:
        for body in world.iter("body"):
            for g in body.findall("geom"):
                g.set("conaffinity", "1")
    # otherwise robot geoms have conaffinity 0: they touch the ground only
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")
