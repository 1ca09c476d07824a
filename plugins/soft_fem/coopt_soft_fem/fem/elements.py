"""Corotational linear-elastic tetrahedra (SOFA's "large" method), vectorized over elements.

Each element's rotation is the frame of its first two edges (Gram-Schmidt), current frame times
rest frame transposed; it is always a proper rotation, also for inverted elements. The elastic
force is ``f = -R K (R^T x - X)`` and the tangent ``R K R^T`` (the usual corotational
approximation that drops the derivative of R). Rigid motions give exactly zero force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ElementData:
    """Rest data of a set of tetrahedra.

    Attributes:
        rest: Rest node positions ``(ne, 4, 3)``.
        stiffness: Rest stiffness ``(ne, 12, 12)`` in the rest frame of the nodes given.
        rest_frame: Edge frame of the rest shape ``(ne, 3, 3)`` (columns are axes).
        volume: Rest volumes ``(ne,)``.
        sqrt_stiffness: ``S`` with ``S S^T = K``, ``(ne, 12, 6)`` (K has rank 6).
    """

    rest: np.ndarray
    stiffness: np.ndarray
    rest_frame: np.ndarray
    volume: np.ndarray
    sqrt_stiffness: np.ndarray

    def subset(self, idx: np.ndarray) -> ElementData:
        """The data of elements ``idx``."""
        return ElementData(self.rest[idx], self.stiffness[idx], self.rest_frame[idx], self.volume[idx],
                           self.sqrt_stiffness[idx])


def isotropic_elasticity(young: np.ndarray, poisson: np.ndarray) -> np.ndarray:
    """Voigt elasticity matrices ``(ne, 6, 6)`` (engineering shear strains)."""
    young = np.asarray(young, dtype=float)
    poisson = np.asarray(poisson, dtype=float)
    lam = young * poisson / ((1 + poisson) * (1 - 2 * poisson))
    mu = young / (2 * (1 + poisson))
    c = np.zeros(young.shape + (6, 6))
    c[..., :3, :3] = lam[..., None, None]
    for i in range(3):
        c[..., i, i] += 2 * mu
        c[..., 3 + i, 3 + i] = mu
    return c


def element_data(rest: np.ndarray, young: np.ndarray, poisson: np.ndarray) -> ElementData:
    """Precompute stiffness matrices and frames of tetrahedra with rest positions ``rest (ne,4,3)``."""
    rest = np.asarray(rest, dtype=float)
    ne = rest.shape[0]
    dm = np.transpose(rest[:, 1:] - rest[:, :1], (0, 2, 1))  # columns are edges
    vol = np.linalg.det(dm) / 6.0
    dm_inv = np.linalg.inv(dm)
    grads = np.zeros((ne, 4, 3))
    grads[:, 1:] = dm_inv  # rows of Dm^-1 are gradients of shape functions 1..3
    grads[:, 0] = -dm_inv.sum(axis=1)
    b = np.zeros((ne, 6, 12))
    for a in range(4):
        gx, gy, gz = grads[:, a, 0], grads[:, a, 1], grads[:, a, 2]
        c = 3 * a
        b[:, 0, c], b[:, 1, c + 1], b[:, 2, c + 2] = gx, gy, gz
        b[:, 3, c], b[:, 3, c + 1] = gy, gx
        b[:, 4, c + 1], b[:, 4, c + 2] = gz, gy
        b[:, 5, c], b[:, 5, c + 2] = gz, gx
    cmat = isotropic_elasticity(young, poisson)
    k = np.einsum("e,eai,eab,ebj->eij", vol, b, cmat, b)
    k = 0.5 * (k + np.transpose(k, (0, 2, 1)))
    w, v = np.linalg.eigh(k)
    sq = v[:, :, 6:] * np.sqrt(np.clip(w[:, 6:], 0, None))[:, None, :]
    return ElementData(rest, k, edge_frames(rest), vol, sq)


def edge_frames(x: np.ndarray) -> np.ndarray:
    """Orthonormal frames ``(ne, 3, 3)`` (columns e1, e2, e3) from edges 0-1 and 0-2 of each element."""
    e1 = x[:, 1] - x[:, 0]
    e1 = e1 / np.linalg.norm(e1, axis=1, keepdims=True)
    e3 = np.cross(e1, x[:, 2] - x[:, 0])
    e3 = e3 / np.linalg.norm(e3, axis=1, keepdims=True)
    e2 = np.cross(e3, e1)
    return np.stack([e1, e2, e3], axis=2)


def rotations(x: np.ndarray, data: ElementData) -> np.ndarray:
    """Element rotations ``R = F_cur F_rest^T`` for current positions ``x (ne, 4, 3)``."""
    return np.matmul(edge_frames(x), np.transpose(data.rest_frame, (0, 2, 1)))


def elastic_forces(x: np.ndarray, data: ElementData, rot: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Corotational elastic forces on element nodes.

    Args:
        x: Current positions ``(ne, 4, 3)``.
        data: Rest data.
        rot: Precomputed rotations (optional).

    Returns:
        ``(forces (ne, 4, 3), rotations (ne, 3, 3))``.
    """
    r = rotations(x, data) if rot is None else rot
    u = np.matmul(x, r) - data.rest  # rows: (R^T x_a - X_a)^T
    f_local = -np.matmul(data.stiffness, u.reshape(-1, 12, 1)).reshape(-1, 4, 3)
    return np.matmul(f_local, np.transpose(r, (0, 2, 1))), r


def tangent_blocks(rot: np.ndarray, data: ElementData) -> np.ndarray:
    """Corotational tangent stiffness ``R K R^T`` per element, ``(ne, 12, 12)``."""
    k = data.stiffness.reshape(-1, 4, 3, 4, 3)
    kt = np.einsum("eik,eakbl,ejl->eaibj", rot, k, rot, optimize=True)
    return kt.reshape(-1, 12, 12)
