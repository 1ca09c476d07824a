"""Mass properties of geoms and links (exact formulas, the same ones MuJoCo uses for its geoms)."""

from __future__ import annotations

import math

import numpy as np

from coopt_robot.description import Geom, Link


def quat_to_mat(q: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """Rotation matrix of a (w, x, y, z) quaternion (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_frame(direction: np.ndarray) -> np.ndarray:
    """A rotation whose third column is ``direction`` (unit)."""
    z0, z1, z2 = (float(v) for v in direction)
    n = math.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
    z0, z1, z2 = z0 / n, z1 / n, z2 / n
    if abs(z0) < 0.9:  # x = e_x cross z
        x0, x1, x2 = 0.0, -z2, z1
    else:  # x = e_y cross z
        x0, x1, x2 = z2, 0.0, -z0
    m = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 / m, x1 / m, x2 / m
    y0, y1, y2 = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0
    return np.array([[x0, y0, z0], [x1, y1, z1], [x2, y2, z2]])


def geom_volume(g: Geom) -> float:
    """Volume of a geom."""
    if g.type == "sphere":
        return 4.0 / 3.0 * math.pi * g.radius**3
    if g.type == "box":
        return 8.0 * g.size[0] * g.size[1] * g.size[2]
    r, h = g.radius, g.length
    return math.pi * r * r * h + 4.0 / 3.0 * math.pi * r**3


def geom_inertial(g: Geom) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre and inertia tensor about the centre (link frame) of one geom.

    A capsule is a cylinder plus two hemispheres (hemisphere centroid 3r/8 from its flat face).
    With an explicit ``mass`` the density is implied by the volume.
    """
    volume = geom_volume(g)
    density = g.mass / volume if g.mass is not None else g.density
    mass = density * volume
    if g.type == "sphere":
        i = 0.4 * mass * g.radius**2
        return mass, g.center, np.eye(3) * i
    if g.type == "box":
        hx, hy, hz = g.size
        local = np.diag([hy * hy + hz * hz, hx * hx + hz * hz, hx * hx + hy * hy]) * mass / 3.0
        rot = quat_to_mat(g.quat)
        return mass, g.center, rot @ local @ rot.T
    r = g.radius
    assert g.fromto is not None
    x1, y1, z1, x2, y2, z2 = g.fromto
    axis = np.array([x2 - x1, y2 - y1, z2 - z1])
    h = math.sqrt(float(axis @ axis))
    m_cyl = density * math.pi * r * r * h
    m_sph = density * 4.0 / 3.0 * math.pi * r**3
    axial = m_cyl * r * r / 2 + m_sph * 0.4 * r * r
    perp = m_cyl * (r * r / 4 + h * h / 12) + m_sph * (0.4 * r * r + h * h / 4 + 3 * h * r / 8)
    center = np.array([(x1 + x2) / 2, (y1 + y2) / 2, (z1 + z2) / 2])
    if h < 1e-12:
        return mass, center, np.eye(3) * perp
    u = axis / h
    uu = np.outer(u, u)
    return mass, center, perp * (np.eye(3) - uu) + axial * uu


def combine(parts: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Combine ``(mass, com, inertia about com)`` of rigidly joined parts (parallel-axis theorem)."""
    mass = sum(m for m, _, _ in parts)
    if mass <= 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    eye = np.eye(3)
    for m, c, i in parts:
        d = c - com
        inertia += i + m * (float(d @ d) * eye - np.outer(d, d))
    return float(mass), np.asarray(com), inertia


def link_inertial(link: Link) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about the COM (link frame) of a link's geoms."""
    return combine([geom_inertial(g) for g in link.geoms])


def principal(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (ascending) and axes (columns, right-handed) of an inertia tensor."""
    vals, vecs = np.linalg.eigh(inertia)
    if np.linalg.det(vecs) < 0:
        vecs[:, 0] = -vecs[:, 0]
    return vals, vecs


def mat_to_quat(rot: np.ndarray) -> np.ndarray:
    """(w, x, y, z) quaternion of a rotation matrix."""
    m = rot
    t = np.trace(m)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (x-y-z extrinsic, as PyBullet's ``getEulerFromQuaternion``) of (w, x, y, z) quats.

    Works on a single quaternion ``(4,)`` or a batch ``(n, 4)``.
    """
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)
