"""A simulator-neutral description of an articulated robot.

Design spaces of kind ``"articulated"`` produce a :class:`RobotDescription`; simulators compile it
(MuJoCo through MJCF, PyBullet through URDF). The description is a tree of :class:`Link` objects.

Conventions (all lengths in metres, angles in radians, masses in kg, densities in kg/m^3):

- Every link has a frame placed at ``pos`` with orientation ``quat`` (w, x, y, z) in its parent's
  frame. The link's :class:`Joint` (if any) sits at the origin of the link frame, its ``axis``
  expressed in the link frame. This matches both URDF (child frame = joint frame) and MJCF (joint
  ``pos`` 0 in the body), so the link frames of the compiled models coincide across engines.
- Geoms are expressed in their link's frame. A geom has either a ``density`` (its mass follows its
  volume) or an explicit ``mass``.
- The root link is attached to the world by ``RobotDescription.root_joint``: ``"free"`` (6 DOF),
  ``"planar"`` (slide along x, slide along z, hinge about y: the Roboschool Hopper/Walker) or
  ``"fixed"``. The root starts at ``spawn_pos``.
- A link without a joint is welded to its parent.
- Actuators are torque motors: ``torque = gear * clip(ctrl, *ctrl_range)``.

Example::

    leg = Link("leg", pos=(0, 0, -0.2), joint=Joint("knee", axis=(0, -1, 0), range=(-2.6, 0)),
               geoms=[Geom.capsule((0, 0, 0), (0, 0, -0.5), radius=0.04)])
    robot = RobotDescription("stick", root=Link("torso", geoms=[Geom.sphere(0.1)], children=[leg]),
                             actuators=[Actuator("knee", gear=100.0)], spawn_pos=(0, 0, 1.0))
    robot.total_mass()

The API is stable: other plugins (the graph grammar) build these objects directly.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from coopt_core.errors import InvalidDesignError

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

GEOM_TYPES = ("capsule", "sphere", "box")
JOINT_TYPES = ("hinge", "slide")
ROOT_JOINTS = ("free", "planar", "fixed")


def _vec(v: Sequence[float], n: int, what: str) -> tuple[float, ...]:
    arr = np.asarray(v, dtype=np.float64).reshape(-1)
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise InvalidDesignError(f"{what} must be {n} finite numbers; got {v!r}.")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class Geom:
    """A collision and visual shape of a link.

    Attributes:
        type: ``"capsule"``, ``"sphere"`` or ``"box"``.
        size: Capsule and sphere: ``(radius,)``. Box: half-extents ``(hx, hy, hz)``.
        fromto: Capsule only: its two segment end points ``(x1, y1, z1, x2, y2, z2)`` in the link frame.
        pos: Sphere and box centre in the link frame (ignored for capsules).
        quat: Box orientation (w, x, y, z) in the link frame.
        density: Density; used when ``mass`` is None.
        mass: Explicit mass, overriding the density.
        friction: Sliding friction coefficient.
        rgba: Colour for rendering.
        name: Optional name (generated when empty).
    """

    type: str
    size: tuple[float, ...]
    fromto: tuple[float, ...] | None = None
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = (1.0, 0.0, 0.0, 0.0)
    density: float = 1000.0
    mass: float | None = None
    friction: float = 0.8
    rgba: tuple[float, float, float, float] = (0.8, 0.6, 0.4, 1.0)
    name: str = ""

    @staticmethod
    def capsule(p1: Sequence[float], p2: Sequence[float], radius: float, **kw: Any) -> Geom:
        """A capsule around the segment ``p1``-``p2`` (link frame)."""
        return Geom("capsule", (float(radius),), fromto=tuple(float(x) for x in (*p1, *p2)), **kw)

    @staticmethod
    def sphere(radius: float, pos: Sequence[float] = (0.0, 0.0, 0.0), **kw: Any) -> Geom:
        """A sphere of ``radius`` centred at ``pos`` (link frame)."""
        return Geom("sphere", (float(radius),), pos=tuple(float(x) for x in pos), **kw)  # type: ignore[arg-type]

    @staticmethod
    def box(half_extents: Sequence[float], pos: Sequence[float] = (0.0, 0.0, 0.0), **kw: Any) -> Geom:
        """A box with ``half_extents`` centred at ``pos`` (link frame)."""
        return Geom("box", tuple(float(x) for x in half_extents), pos=tuple(float(x) for x in pos), **kw)  # type: ignore[arg-type]

    @property
    def radius(self) -> float:
        """Radius of a capsule or sphere."""
        return self.size[0]

    @property
    def length(self) -> float:
        """Capsule segment length (0 for other types)."""
        if self.type != "capsule" or self.fromto is None:
            return 0.0
        a = np.asarray(self.fromto[:3])
        b = np.asarray(self.fromto[3:])
        return float(np.linalg.norm(b - a))

    @property
    def center(self) -> np.ndarray:
        """Geometric centre in the link frame."""
        if self.type == "capsule" and self.fromto is not None:
            return (np.asarray(self.fromto[:3]) + np.asarray(self.fromto[3:])) / 2
        return np.asarray(self.pos, dtype=np.float64)

    def validate(self, where: str) -> None:
        """Raise :class:`InvalidDesignError` if the geom is malformed."""
        if self.type not in GEOM_TYPES:
            raise InvalidDesignError(f"{where}: geom type '{self.type}' is not one of {GEOM_TYPES}.")
        need = 3 if self.type == "box" else 1
        _vec(self.size, need, f"{where}: size of {self.type} geom")
        if any(s <= 0 for s in self.size):
            raise InvalidDesignError(f"{where}: geom sizes must be positive; got {self.size}.")
        if self.type == "capsule":
            if self.fromto is None:
                raise InvalidDesignError(f"{where}: a capsule needs fromto (two end points).")
            _vec(self.fromto, 6, f"{where}: capsule fromto")
        _vec(self.pos, 3, f"{where}: geom pos")
        _vec(self.quat, 4, f"{where}: geom quat")
        if self.mass is not None and not (math.isfinite(self.mass) and self.mass > 0):
            raise InvalidDesignError(f"{where}: geom mass must be positive; got {self.mass!r}.")
        if self.mass is None and not (math.isfinite(self.density) and self.density > 0):
            raise InvalidDesignError(f"{where}: geom density must be positive; got {self.density!r}.")
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise InvalidDesignError(f"{where}: friction must be >= 0; got {self.friction!r}.")


@dataclass(frozen=True)
class Joint:
    """The joint connecting a link to its parent, at the link frame's origin.

    Attributes:
        name: Unique joint name.
        type: ``"hinge"`` (revolute) or ``"slide"`` (prismatic).
        axis: Joint axis in the link frame (normalised on compile).
        range: ``(lower, upper)`` limits (radians or metres), or None for an unlimited joint.
        damping: Viscous damping (N m s / rad).
        stiffness: Spring stiffness towards position 0 (N m / rad).
        armature: Rotor inertia added to the joint (kg m^2).
        initial: Position the joint is reset to at the start of an episode (before reset noise);
            clipped into ``range``.
    """

    name: str
    type: str = "hinge"
    axis: Vec3 = (0.0, 0.0, 1.0)
    range: tuple[float, float] | None = None
    damping: float = 0.0
    stiffness: float = 0.0
    armature: float = 0.0
    initial: float = 0.0

    def validate(self, where: str) -> None:
        """Raise :class:`InvalidDesignError` if the joint is malformed."""
        if self.type not in JOINT_TYPES:
            raise InvalidDesignError(f"{where}: joint type '{self.type}' is not one of {JOINT_TYPES}.")
        axis = np.asarray(_vec(self.axis, 3, f"{where}: joint axis"))
        if np.linalg.norm(axis) < 1e-9:
            raise InvalidDesignError(f"{where}: joint axis must be non-zero.")
        if self.range is not None:
            lo, hi = _vec(self.range, 2, f"{where}: joint range")
            if not lo < hi:
                raise InvalidDesignError(f"{where}: joint range lower {lo} must be below upper {hi}.")
        for attr in ("damping", "stiffness", "armature"):
            v = getattr(self, attr)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidDesignError(f"{where}: joint {attr} must be >= 0; got {v!r}.")


@dataclass
class Link:
    """A rigid link: a frame, an optional joint to its parent, geoms and child links.

    Attributes:
        name: Unique link name.
        pos: Position of the link frame in the parent link frame (for the root: ignored, see ``spawn_pos``).
        quat: Orientation (w, x, y, z) of the link frame in the parent frame.
        joint: The joint to the parent; None welds the link to its parent.
        geoms: Shapes; the link's mass and inertia follow from them.
        children: Child links.
    """

    name: str
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = (1.0, 0.0, 0.0, 0.0)
    joint: Joint | None = None
    geoms: list[Geom] = field(default_factory=list)
    children: list[Link] = field(default_factory=list)

    def walk(self) -> Iterator[tuple[Link | None, Link]]:
        """Yield ``(parent, link)`` pairs in depth-first pre-order, starting with ``(None, self)``."""
        stack: list[tuple[Link | None, Link]] = [(None, self)]
        while stack:
            parent, link = stack.pop()
            yield parent, link
            stack.extend([(link, c) for c in reversed(link.children)])


@dataclass(frozen=True)
class Actuator:
    """A torque motor on a joint: ``torque = gear * clip(ctrl, *ctrl_range)``.

    Attributes:
        joint: Name of the actuated joint.
        gear: Torque (or force) at unit control.
        ctrl_range: Control limits.
        name: Actuator name (defaults to the joint name).
    """

    joint: str
    gear: float = 1.0
    ctrl_range: tuple[float, float] = (-1.0, 1.0)
    name: str = ""


@dataclass(frozen=True)
class AliveCriterion:
    """When a locomoting robot counts as upright (Roboschool's ``alive_bonus``).

    Attributes:
        min_height: Torso height above the nominal ground that must be exceeded.
        max_abs_pitch: Largest allowed |pitch| of the torso (radians), or None for no pitch test.
    """

    min_height: float = 0.8
    max_abs_pitch: float | None = 1.0


@dataclass
class RobotDescription:
    """An articulated robot, independent of any simulator.

    Attributes:
        name: Model name.
        root: The root link (the torso).
        root_joint: ``"free"``, ``"planar"`` or ``"fixed"``.
        actuators: Torque motors, in action order.
        spawn_pos: Initial world position of the root link frame.
        spawn_quat: Initial orientation of the root link frame.
        feet: Names of links whose ground contact is observed (Roboschool's ``feet_contact``).
        alive: Upright criterion used by locomotion tasks.
        self_collision: Whether the robot's links collide with each other (parent-child pairs never do).
        metadata: Free-form information (design parameters, source).
    """

    name: str
    root: Link
    root_joint: str = "free"
    actuators: list[Actuator] = field(default_factory=list)
    spawn_pos: Vec3 = (0.0, 0.0, 1.0)
    spawn_quat: Quat = (1.0, 0.0, 0.0, 0.0)
    feet: list[str] = field(default_factory=list)
    alive: AliveCriterion = field(default_factory=AliveCriterion)
    self_collision: bool = False
    metadata: dict[str, Any] = field(default_factory=dict)

    # -- traversal --------------------------------------------------------------------------
    def links(self) -> list[Link]:
        """All links in depth-first pre-order (root first); this is the order engines use."""
        return [link for _, link in self.root.walk()]

    def parents(self) -> dict[str, str | None]:
        """Map each link name to its parent's name (None for the root)."""
        return {link.name: (p.name if p is not None else None) for p, link in self.root.walk()}

    def link(self, name: str) -> Link:
        """The link called ``name``."""
        for link in self.links():
            if link.name == name:
                return link
        from coopt_core.errors import unknown_name

        raise unknown_name("link", name, [lk.name for lk in self.links()])

    def joints(self) -> list[Joint]:
        """The links' joints in link order (the root joint is not included)."""
        return [link.joint for link in self.links() if link.joint is not None]

    @property
    def num_joints(self) -> int:
        """Number of (non-root) joints."""
        return len(self.joints())

    @property
    def num_actuators(self) -> int:
        """Number of actuators (the action size)."""
        return len(self.actuators)

    # -- mass properties --------------------------------------------------------------------
    def link_inertial(self, link: Link | str) -> tuple[float, np.ndarray, np.ndarray]:
        """Mass, centre of mass and inertia tensor (about the COM, link frame) of a link."""
        from coopt_robot.inertia import link_inertial

        return link_inertial(self.link(link) if isinstance(link, str) else link)

    def total_mass(self) -> float:
        """Sum of all link masses."""
        return float(sum(self.link_inertial(link)[0] for link in self.links()))

    # -- checks and export ------------------------------------------------------------------
    def validate(self) -> RobotDescription:
        """Check names, joints, geoms and actuators; return self.

        Raises:
            InvalidDesignError: naming the bad element.
        """
        if self.root_joint not in ROOT_JOINTS:
            raise InvalidDesignError(
                f"Robot '{self.name}': root_joint '{self.root_joint}' is not one of {ROOT_JOINTS}."
            )
        _vec(self.spawn_pos, 3, f"Robot '{self.name}': spawn_pos")
        _vec(self.spawn_quat, 4, f"Robot '{self.name}': spawn_quat")
        names: set[str] = set()
        joint_names: set[str] = set()
        for parent, link in self.root.walk():
            where = f"Robot '{self.name}', link '{link.name}'"
            if not link.name or link.name in names:
                raise InvalidDesignError(f"{where}: link names must be unique and non-empty.")
            names.add(link.name)
            _vec(link.pos, 3, f"{where}: pos")
            _vec(link.quat, 4, f"{where}: quat")
            for g in link.geoms:
                g.validate(where)
            if link.joint is not None:
                if parent is None:
                    raise InvalidDesignError(f"{where}: the root link's joint is set by root_joint, not Link.joint.")
                link.joint.validate(where)
                if link.joint.name in joint_names:
                    raise InvalidDesignError(f"{where}: joint name '{link.joint.name}' is used twice.")
                joint_names.add(link.joint.name)
            moving = link.joint is not None or (parent is None and self.root_joint != "fixed")
            if moving and not link.geoms and not link.children:
                raise InvalidDesignError(f"{where}: a moving link needs at least one geom (it would have no mass).")
        for a in self.actuators:
            if a.joint not in joint_names:
                from coopt_core.errors import did_you_mean

                raise InvalidDesignError(
                    f"Robot '{self.name}': actuator on unknown joint '{a.joint}'.{did_you_mean(a.joint, joint_names)} "
                    f"Joints: {sorted(joint_names)}."
                )
            if not (math.isfinite(a.gear) and a.gear > 0):
                raise InvalidDesignError(f"Robot '{self.name}': actuator '{a.joint}' gear must be positive.")
        for foot in self.feet:
            if foot not in names:
                raise InvalidDesignError(f"Robot '{self.name}': foot '{foot}' is not a link.")
        return self

    def to_mjcf(self, **kwargs: Any) -> str:
        """MJCF XML text of this robot (see :func:`coopt_robot.mjcf.to_mjcf`)."""
        from coopt_robot.mjcf import to_mjcf

        return to_mjcf(self, **kwargs)

    def to_urdf(self, **kwargs: Any) -> str:
        """URDF XML text of this robot (see :func:`coopt_robot.urdf.to_urdf`)."""
        from coopt_robot.urdf import to_urdf

        return to_urdf(self, **kwargs)

    def with_spawn(self, pos: Sequence[float]) -> RobotDescription:
        """A copy placed at ``pos``."""
        return replace(self, spawn_pos=_vec(pos, 3, "spawn_pos"))  # type: ignore[arg-type]

    def actuated_joint_names(self) -> list[str]:
        """Joint names in action order."""
        return [a.joint for a in self.actuators]
