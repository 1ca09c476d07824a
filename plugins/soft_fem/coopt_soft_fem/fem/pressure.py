"""Follower pressure on chamber walls: forces are ``p * dV/dx`` of the enclosed volume.

For a closed, outward-oriented triangle surface ``V = sum a.(b x c) / 6``; its gradient equals the
usual follower load (``p * area * normal / 3`` at each corner) summed over the closed surface, and
its Hessian gives the (non-symmetric in general, here symmetric) load stiffness.
"""

from __future__ import annotations

import numpy as np


def chamber_volume(x: np.ndarray, faces: np.ndarray) -> float:
    """Volume (mm^3) enclosed by the oriented triangles ``faces`` at positions ``x (n, 3)``."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    return float(np.einsum("fi,fi->", a, np.cross(b, c)) / 6.0)


def pressure_forces(x: np.ndarray, faces: np.ndarray, p_face: np.ndarray) -> np.ndarray:
    """Nodal forces ``(n, 3)`` of face pressures ``p_face (nf,)`` (kPa -> mN with mm^2)."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    s = p_face[:, None] / 6.0
    f = np.zeros_like(x)
    np.add.at(f, faces[:, 0], s * np.cross(b, c))
    np.add.at(f, faces[:, 1], s * np.cross(c, a))
    np.add.at(f, faces[:, 2], s * np.cross(a, b))
    return f


def _skew(v: np.ndarray) -> np.ndarray:
    z = np.zeros(v.shape[:-1])
    return np.stack(
        [np.stack([z, -v[..., 2], v[..., 1]], -1), np.stack([v[..., 2], z, -v[..., 0]], -1),
         np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def pressure_jacobian_blocks(x: np.ndarray, faces: np.ndarray, p_face: np.ndarray):
    """``d f / d x`` of :func:`pressure_forces` as 3x3 blocks.

    Returns:
        ``(rows, cols, blocks)``: node index arrays ``(6 nf,)`` and blocks ``(6 nf, 3, 3)`` where
        block ``k`` is ``d f[rows[k]] / d x[cols[k]]``.
    """
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    s = (p_face / 6.0)[:, None, None]
    xa, xb, xc = _skew(x[a]) * s, _skew(x[b]) * s, _skew(x[c]) * s
    # f_a = s (b x c): d/db = -[c]x, d/dc = [b]x ; cyclic for b and c.
    rows = np.concatenate([a, a, b, b, c, c])
    cols = np.concatenate([b, c, c, a, a, b])
    blocks = np.concatenate([-xc, xb, -xa, xc, -xb, xa])
    return rows, cols, blocks
