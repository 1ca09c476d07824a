"""Snapshot POD: a displacement basis from snapshots, plus exact planar rigid-motion modes."""

from __future__ import annotations

import numpy as np

from coopt_core.errors import ConfigError


def pod_basis(displacements: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Left singular vectors of snapshot displacements, kept until the discarded part is below ``tol``.

    The criterion is SOFA ModelOrderReduction's: keep ``k`` modes with
    ``sqrt(sum_{i>k} s_i^2 / sum_i s_i^2) <= tol`` (the relative RMS of what is discarded).

    Args:
        displacements: ``(S, n, 3)`` displacements from the rest shape.
        tol: Largest allowed relative RMS of the discarded singular values.

    Returns:
        ``(modes (n, 3, k), singular values (all))``.
    """
    if not 0.0 <= tol < 1.0:
        raise ConfigError(f"POD mode tolerance must lie in [0, 1); got {tol!r}.")
    s_count, n, _ = displacements.shape
    d = displacements.reshape(s_count, 3 * n).T
    u, s, _ = np.linalg.svd(d, full_matrices=False)
    energy = s**2
    total = energy.sum()
    if total <= 0:
        return np.zeros((n, 3, 0)), s
    tail = np.sqrt(np.clip(1.0 - np.cumsum(energy) / total, 0.0, None))  # after keeping i+1 modes
    ok = tail <= max(tol, 1e-7)  # round-off floor (1e-14 in energy): tol=0 keeps only non-zero modes
    k = int(np.argmax(ok)) + 1 if np.any(ok) else len(s)
    return u[:, :k].reshape(n, 3, k), s


def rigid_planar_modes(rest: np.ndarray) -> np.ndarray:
    """Translations and the two modes that span any rotation about the z axis through the origin.

    ``(R_z(t) - I) X = sin t (e_z x X) + (cos t - 1) X_xy``: with ``e_z x X`` and ``X_xy`` in the
    basis, a yaw of the whole robot (about the disk axis) is represented exactly at any angle.
    """
    n = rest.shape[0]
    modes = np.zeros((n, 3, 5))
    for k in range(3):
        modes[:, k, k] = 1.0
    modes[:, 0, 3], modes[:, 1, 3] = -rest[:, 1], rest[:, 0]
    modes[:, 0, 4], modes[:, 1, 4] = rest[:, 0], rest[:, 1]
    return modes


def orthonormal_basis(parts: list[np.ndarray], rel_tol: float = 1e-10) -> np.ndarray:
    """Orthonormalize the columns of several ``(n, 3, k)`` bases (rigid modes first), dropping dependent ones."""
    mats = [p.reshape(p.shape[0] * 3, -1) for p in parts if p.shape[2]]
    a = np.hstack(mats)
    n = parts[0].shape[0]
    q, r = np.linalg.qr(a)
    diag = np.abs(np.diag(r))
    keep = diag > rel_tol * diag.max()
    # re-orthonormalize the kept columns in their original order
    q2, _ = np.linalg.qr(a[:, keep])
    return q2.reshape(n, 3, -1)
