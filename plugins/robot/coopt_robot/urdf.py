"""Export a :class:`~coopt_robot.description.RobotDescription` to URDF (for PyBullet and others).

Each link's URDF frame is its joint frame, as in the description. A ``"planar"`` root becomes a fixed
base with two massless prismatic links (x, then z) and a revolute joint about y; a ``"free"`` root is
the floating base. Inertias are written in full from :mod:`coopt_robot.inertia`; load with
``pybullet.URDF_USE_INERTIA_FROM_FILE`` to use them. URDF has no joint stiffness or armature: those
are MuJoCo-only (PyBullet's Roboschool robots ignore them too).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from coopt_robot.description import Geom, Link, RobotDescription
from coopt_robot.inertia import axis_frame, link_inertial, mat_to_quat, quat_to_rpy

PLANAR_LINKS = ("planar_base", "planar_x", "planar_z")
"""Names of the helper links of a planar root, in URDF order."""


def _f(values: object) -> str:
    arr = np.atleast_1d(np.asarray(values, dtype=np.float64))
    return " ".join(f"{v:.9g}" for v in arr)


def _origin(parent: ET.Element, xyz: object, quat: object = (1, 0, 0, 0)) -> None:
    ET.SubElement(parent, "origin", {"xyz": _f(xyz), "rpy": _f(quat_to_rpy(np.asarray(quat, dtype=np.float64)))})


def _shape(parent: ET.Element, g: Geom) -> None:
    if g.type == "capsule":
        assert g.fromto is not None
        a, b = np.asarray(g.fromto[:3]), np.asarray(g.fromto[3:])
        rot = axis_frame(b - a) if g.length > 1e-12 else np.eye(3)
        _origin(parent, (a + b) / 2, mat_to_quat(rot))
        geo = ET.SubElement(parent, "geometry")
        ET.SubElement(geo, "capsule", {"radius": f"{g.radius:.9g}", "length": f"{g.length:.9g}"})
    elif g.type == "sphere":
        _origin(parent, g.pos)
        geo = ET.SubElement(parent, "geometry")
        ET.SubElement(geo, "sphere", {"radius": f"{g.radius:.9g}"})
    else:
        _origin(parent, g.pos, g.quat)
        geo = ET.SubElement(parent, "geometry")
        ET.SubElement(geo, "box", {"size": _f(2 * np.asarray(g.size))})


def _link_element(robot_el: ET.Element, link: Link) -> None:
    el = ET.SubElement(robot_el, "link", {"name": link.name})
    mass, com, inertia = link_inertial(link)
    inertial = ET.SubElement(el, "inertial")
    _origin(inertial, com)
    ET.SubElement(inertial, "mass", {"value": f"{mass:.12g}"})
    i = inertia
    ET.SubElement(inertial, "inertia", {
        "ixx": f"{i[0, 0]:.12g}", "iyy": f"{i[1, 1]:.12g}", "izz": f"{i[2, 2]:.12g}",
        "ixy": f"{i[0, 1]:.12g}", "ixz": f"{i[0, 2]:.12g}", "iyz": f"{i[1, 2]:.12g}"})
    if link.geoms:
        contact = ET.SubElement(el, "contact")
        ET.SubElement(contact, "lateral_friction", {"value": f"{max(g.friction for g in link.geoms):.9g}"})
    for k, g in enumerate(link.geoms):
        vis = ET.SubElement(el, "visual", {"name": g.name or f"{link.name}_geom{k}"})
        _shape(vis, g)
        mat = ET.SubElement(vis, "material", {"name": f"{link.name}_mat{k}"})
        ET.SubElement(mat, "color", {"rgba": _f(g.rgba)})
        col = ET.SubElement(el, "collision", {"name": g.name or f"{link.name}_geom{k}"})
        _shape(col, g)


def _empty_link(robot_el: ET.Element, name: str) -> None:
    el = ET.SubElement(robot_el, "link", {"name": name})
    inertial = ET.SubElement(el, "inertial")
    _origin(inertial, (0, 0, 0))
    ET.SubElement(inertial, "mass", {"value": "0"})
    ET.SubElement(inertial, "inertia", {"ixx": "0", "iyy": "0", "izz": "0", "ixy": "0", "ixz": "0", "iyz": "0"})


def _joint_element(robot_el: ET.Element, name: str, jtype: str, parent: str, child: str, xyz: object,
                   quat: object, axis: object, rng: tuple[float, float] | None, damping: float, effort: float) -> None:
    el = ET.SubElement(robot_el, "joint", {"name": name, "type": jtype})
    ET.SubElement(el, "parent", {"link": parent})
    ET.SubElement(el, "child", {"link": child})
    _origin(el, xyz, quat)
    if jtype != "fixed":
        ET.SubElement(el, "axis", {"xyz": _f(np.asarray(axis) / np.linalg.norm(axis))})
        ET.SubElement(el, "dynamics", {"damping": f"{damping:.9g}", "friction": "0"})
        if rng is not None:
            ET.SubElement(el, "limit", {"lower": f"{rng[0]:.9g}", "upper": f"{rng[1]:.9g}",
                                        "effort": f"{effort:.9g}", "velocity": "100"})
        elif jtype == "prismatic":  # URDF requires limits on prismatic joints; these never bind
            ET.SubElement(el, "limit", {"lower": "-1000", "upper": "1000", "effort": "0", "velocity": "1000"})


def to_urdf(robot: RobotDescription) -> str:
    """URDF text for ``robot``.

    The root link frame is the URDF base (``"free"``/``"fixed"``) or sits on the planar helper
    links (``"planar"``); pass ``robot.spawn_pos`` as the base position when loading.
    """
    robot.validate()
    robot_el = ET.Element("robot", {"name": robot.name})
    gear = {a.joint: a.gear for a in robot.actuators}
    if robot.root_joint == "planar":
        base, px, pz = PLANAR_LINKS
        for name in PLANAR_LINKS:
            _empty_link(robot_el, name)
        _joint_element(robot_el, "rootx", "prismatic", base, px, (0, 0, 0), (1, 0, 0, 0), (1, 0, 0), None, 0, 0)
        _joint_element(robot_el, "rootz", "prismatic", px, pz, (0, 0, 0), (1, 0, 0, 0), (0, 0, 1), None, 0, 0)
        _joint_element(robot_el, "rooty", "continuous", pz, robot.root.name, (0, 0, 0), (1, 0, 0, 0), (0, 1, 0),
                       None, 0, 0)
    for parent, link in robot.root.walk():
        _link_element(robot_el, link)
        if parent is None:
            continue
        j = link.joint
        if j is None:
            _joint_element(robot_el, f"{link.name}_fixed", "fixed", parent.name, link.name, link.pos, link.quat,
                           (0, 0, 1), None, 0, 0)
        else:
            jtype = ("revolute" if j.range is not None else "continuous") if j.type == "hinge" else "prismatic"
            _joint_element(robot_el, j.name, jtype, parent.name, link.name, link.pos, link.quat, j.axis, j.range,
                           j.damping, gear.get(j.name, 0.0))
    ET.indent(robot_el)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot_el, encoding="unicode")


