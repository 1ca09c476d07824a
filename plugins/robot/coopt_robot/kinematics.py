"""Forward kinematics of a :class:`~coopt_robot.description.RobotDescription` (no simulator needed)."""

from __future__ import annotations

import numpy as np

from coopt_robot.description import Geom, RobotDescription
from coopt_robot.inertia import quat_to_mat


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def link_poses(robot: RobotDescription, joint_pos: dict[str, float] | None = None,
               root_pos: np.ndarray | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World ``(position, rotation matrix)`` of every link frame.

    Args:
        robot: The robot.
        joint_pos: Joint positions by name (0 where missing).
        root_pos: Root position (``spawn_pos`` when None); the root keeps ``spawn_quat``.
    """
    joint_pos = joint_pos or {}
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    root = np.asarray(robot.spawn_pos if root_pos is None else root_pos, dtype=np.float64)
    out[robot.root.name] = (root, quat_to_mat(robot.spawn_quat))
    for parent, link in robot.root.walk():
        if parent is None:
            continue
        ppos, prot = out[parent.name]
        pos = ppos + prot @ np.asarray(link.pos)
        rot = prot @ quat_to_mat(link.quat)
        if link.joint is not None:
            q = joint_pos.get(link.joint.name, 0.0)
            axis = np.asarray(link.joint.axis, dtype=np.float64)
            if link.joint.type == "hinge":
                rot = rot @ _axis_angle(axis, q)
            else:
                pos = pos + rot @ (axis / np.linalg.norm(axis) * q)
        out[link.name] = (pos, rot)
    return out


def geom_min_z(g: Geom, pos: np.ndarray, rot: np.ndarray) -> float:
    """Lowest world z of a geom on a link at ``(pos, rot)``."""
    if g.type == "capsule":
        assert g.fromto is not None
        a = pos + rot @ np.asarray(g.fromto[:3])
        b = pos + rot @ np.asarray(g.fromto[3:])
        return float(min(a[2], b[2]) - g.radius)
    c = pos + rot @ np.asarray(g.pos)
    if g.type == "sphere":
        return float(c[2] - g.radius)
    grot = rot @ quat_to_mat(g.quat)
    return float(c[2] - np.abs(grot[2, :]) @ np.asarray(g.size))


def lowest_point(robot: RobotDescription, joint_pos: dict[str, float] | None = None) -> float:
    """Lowest world z of the robot's geometry at ``spawn_pos`` and the given joint positions."""
    poses = link_poses(robot, joint_pos)
    return min(geom_min_z(g, *poses[link.name]) for link in robot.links() for g in link.geoms)


def initial_joint_positions(robot: RobotDescription) -> dict[str, float]:
    """Each joint's ``initial`` value clipped into its range (the noise-free reset pose)."""
    out = {}
    for j in robot.joints():
        q = j.initial
        if j.range is not None:
            q = float(np.clip(q, *j.range))
        out[j.name] = q
    return out
