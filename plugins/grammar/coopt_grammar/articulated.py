"""Compile a design graph into a simulator-neutral :class:`coopt_robot.description.RobotDescription`.

Terminal *node* symbols are rigid links; their attributes (see ``grammars/hexapod.yaml``) give
``capsules`` ``[[x1, y1, z1, x2, y2, z2, radius], ...]`` and named ``sockets`` (attachment points).
Terminal *edge* symbols are joints: the child link is placed at the parent's ``socket``, rotated by
``rotate`` (``[[axis, degrees], ...]``, intrinsic), and moves about ``hinges``
(``[[axis, lower_deg, upper_deg], ...]``; several hinges make a ball joint of chained hinges through
massless intermediate frames), each driven by a motor with the edge's ``actuator`` class.

A reflected edge (the second copy of a mirrored edge) builds its subtree as the mirror image across
the parent's x-z plane: positions ``(x, y, z) -> (x, -y, z)``, frames ``R -> M R M`` and hinge axes
``a -> -M a`` (axes are pseudo-vectors), so equal joint angles give mirror-image poses and both
sides keep the same limits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from coopt_core.errors import InvalidDesignError
from coopt_grammar.graph import DesignGraph, GraphNode

MIRROR = np.diag([1.0, -1.0, 1.0])
AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def axis_vector(axis: str | Sequence[float], where: str) -> np.ndarray:
    """A unit axis from ``"x"``/``"y"``/``"z"`` (optionally ``"-x"``) or three numbers."""
    if isinstance(axis, str):
        sign = -1.0 if axis.startswith("-") else 1.0
        key = axis.lstrip("+-")
        if key not in AXES:
            raise InvalidDesignError(f"{where}: axis '{axis}' is not one of x, y, z, -x, -y, -z or 3 numbers.")
        return sign * np.asarray(AXES[key])
    vec = np.asarray(axis, dtype=np.float64).reshape(-1)
    if vec.size != 3 or not np.all(np.isfinite(vec)) or np.linalg.norm(vec) == 0:
        raise InvalidDesignError(f"{where}: axis {axis!r} must be a non-zero 3-vector.")
    return vec / np.linalg.norm(vec)


def rotation(axis: np.ndarray, degrees: float) -> np.ndarray:
    """Rotation matrix about a unit ``axis`` (Rodrigues)."""
    a = math.radians(float(degrees))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * (k @ k)


def _mat_to_quat(rot: np.ndarray) -> tuple[float, float, float, float]:
    from coopt_robot.inertia import mat_to_quat

    return tuple(float(x) for x in mat_to_quat(rot))  # type: ignore[return-value]


def _default_color(role: str) -> tuple[float, float, float, float]:
    return (0.85, 0.55, 0.25, 1.0) if role == "body" else (0.3, 0.55, 0.85, 1.0)


def compile_robot(
    graph: DesignGraph,
    name: str = "robot",
    density: float = 1000.0,
    friction: float = 1.5,
    min_height: float = 0.08,
    spawn_clearance: float = 0.02,
    joint_marker_radius: float = 0.03,
    metadata: Mapping[str, Any] | None = None,
) -> Any:
    """Build the robot of a design graph.

    Args:
        graph: The design's kinematic tree.
        name: Model name.
        density: Density of every capsule (the spec: 1000 kg/m^3).
        friction: Sliding friction of every capsule (the spec: 1.5).
        min_height: Torso height below which the robot counts as fallen (the spec: 0.08 m).
        spawn_clearance: Gap between the lowest point and the ground at spawn.
        joint_marker_radius: Radius of the small sphere that gives each intermediate frame of a ball
            joint its mass (it lies inside the parent link's capsule).
        metadata: Extra information stored in the description.

    Returns:
        A validated :class:`coopt_robot.description.RobotDescription` with a free root joint.

    Raises:
        InvalidDesignError: If a symbol's attributes are malformed (naming symbol and attribute).
    """
    from coopt_robot.description import Actuator, AliveCriterion, Geom, Joint, Link, RobotDescription

    actuators: list[Actuator] = []
    lowest = [math.inf]
    feet: list[str] = []

    def make_geoms(node: GraphNode, parity: bool, world_r: np.ndarray, world_p: np.ndarray, label: str) -> list:
        attrs = graph.attrs(node)
        where = f"Grammar '{graph.grammar.name}', symbol '{node.symbol}'"
        caps = attrs.get("capsules")
        if not isinstance(caps, list) or not caps:
            raise InvalidDesignError(f"{where}: attribute 'capsules' must list [x1, y1, z1, x2, y2, z2, radius].")
        out = []
        for k, cap in enumerate(caps):
            vals = np.asarray(cap, dtype=np.float64).reshape(-1)
            if vals.size != 7 or vals[6] <= 0:
                raise InvalidDesignError(f"{where}: capsule {k} {cap!r} must be [x1, y1, z1, x2, y2, z2, radius>0].")
            p1, p2 = vals[:3], vals[3:6]
            if parity:
                p1, p2 = MIRROR @ p1, MIRROR @ p2
            for p in (p1, p2):
                lowest[0] = min(lowest[0], float((world_p + world_r @ p)[2] - vals[6]))
            out.append(Geom.capsule(p1, p2, vals[6], density=density, friction=friction,
                                    rgba=_default_color(str(attrs.get("role", "limb"))), name=f"{label}_c{k}"))
        return out

    def socket(parent: GraphNode, key: str, where: str) -> np.ndarray:
        sockets = graph.attrs(parent).get("sockets") or {}
        if key not in sockets:
            raise InvalidDesignError(
                f"{where}: parent symbol '{parent.symbol}' has no socket '{key}'; its sockets: {sorted(sockets)}."
            )
        return np.asarray(sockets[key], dtype=np.float64).reshape(3)

    def build(node: GraphNode, parity: bool, world_r: np.ndarray, world_p: np.ndarray) -> Any:
        label = f"n{node.id}_{node.symbol.lower()}"
        link = Link(label, geoms=make_geoms(node, parity, world_r, world_p, label))
        if not node.children:
            feet.append(label)
        for cid in node.children:
            child = graph.nodes[cid]
            link.children.append(attach(child, parity ^ child.reflect, node, world_r, world_p))
        return link

    def attach(child: GraphNode, parity: bool, parent: GraphNode, par_r: np.ndarray, par_p: np.ndarray) -> Any:
        attrs = graph.edge_attrs(child)
        where = f"Grammar '{graph.grammar.name}', joint symbol '{child.edge}'"
        pos = socket(parent, str(attrs.get("socket", "")), where)
        rot = np.eye(3)
        for item in attrs.get("rotate") or []:
            rot = rot @ rotation(axis_vector(item[0], where), float(item[1]))
        if parity:
            pos, rot = MIRROR @ pos, MIRROR @ rot @ MIRROR
        hinges = attrs.get("hinges") or []
        act = dict(attrs.get("actuator") or {})
        unknown = set(act) - {"damping", "armature", "stiffness", "gear"}
        if unknown:
            raise InvalidDesignError(f"{where}: unknown actuator keys {sorted(unknown)}; valid: damping, armature, "
                                     "stiffness, gear.")
        world_r = par_r @ rot
        world_p = par_p + par_r @ pos
        base = f"n{child.id}_{str(child.edge).lower()}"
        frames: list[Any] = []
        for k, hinge in enumerate(hinges):
            if len(hinge) != 3 or not float(hinge[1]) < float(hinge[2]):
                raise InvalidDesignError(f"{where}: hinge {hinge!r} must be [axis, lower, upper] with lower < upper.")
            axis = axis_vector(hinge[0], where)
            if parity:
                axis = -(MIRROR @ axis)
            jname = f"{base}_{k}" if len(hinges) > 1 else base
            joint = Joint(jname, "hinge", tuple(float(a) for a in axis),
                          (math.radians(float(hinge[1])), math.radians(float(hinge[2]))),
                          damping=float(act.get("damping", 0.0)), stiffness=float(act.get("stiffness", 0.0)),
                          armature=float(act.get("armature", 0.0)))
            actuators.append(Actuator(jname, gear=float(act.get("gear", 1.0))))
            frames.append(joint)
        if not frames:  # a fixed edge
            link = build(child, parity, world_r, world_p)
            link.pos, link.quat = tuple(pos), _mat_to_quat(rot)
            return link
        # hinge k > 0 sits in a massless frame chained under hinge k-1; the last carries the geoms
        link = build(child, parity, world_r, world_p)
        link.joint = frames[-1]
        for joint in reversed(frames[:-1]):
            # engines need mass on every moving body: a small marker sphere (white, as the thesis draws
            # ball joints) inside the parent's capsule; its mass is negligible next to the links'
            marker = Geom.sphere(joint_marker_radius, density=density, friction=friction,
                                 rgba=(1.0, 1.0, 1.0, 1.0), name=f"{joint.name}_marker")
            link = Link(f"{joint.name}_frame", joint=joint, geoms=[marker], children=[link])
        link.pos, link.quat = tuple(float(x) for x in pos), _mat_to_quat(rot)
        return link

    root_node = graph.nodes[0]
    root = build(root_node, False, np.eye(3), np.zeros(3))
    spawn_z = -lowest[0] + spawn_clearance
    robot = RobotDescription(
        name=name, root=root, root_joint="free", actuators=actuators, spawn_pos=(0.0, 0.0, spawn_z),
        feet=feet, alive=AliveCriterion(min_height=min_height, max_abs_pitch=None),
        metadata=dict(metadata or {}),
    )
    return robot.validate()
