"""Lawson-Hanson active-set non-negative least squares with a residual stopping tolerance.

SciPy's ``nnls`` has no usable tolerance stop, and ECSW needs one: it stops adding elements once
``||G w - b|| <= tol ||b||``, which is what keeps the selected set small. The solver works on the
Gram matrix ``G^T G`` (formed once), so each active-set solve costs only ``O(k^3)`` for ``k``
active columns, whatever the number of rows.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla


def nnls_tol(g: np.ndarray, b: np.ndarray, tol: float = 0.0, max_active: int | None = None,
             max_iter: int | None = None) -> tuple[np.ndarray, float]:
    """Solve ``min ||G w - b||`` subject to ``w >= 0``, stopping early at relative residual ``tol``.

    Args:
        g: Matrix ``(rows, n)``.
        b: Right-hand side ``(rows,)``.
        tol: Stop when ``||G w - b|| <= tol * ||b||`` (0 solves to optimality).
        max_active: Most non-zero weights.
        max_iter: Most outer iterations (default ``3 n``).

    Returns:
        ``(w, relative residual)``.
    """
    g = np.asarray(g, dtype=float)
    b = np.asarray(b, dtype=float)
    n = g.shape[1]
    gram = g.T @ g
    gtb = g.T @ b
    bb = float(b @ b)
    bnorm = np.sqrt(bb) or 1.0
    w = np.zeros(n)
    passive = np.zeros(n, dtype=bool)
    max_active = n if max_active is None else int(max_active)
    max_iter = 3 * n if max_iter is None else int(max_iter)
    scale = np.sqrt(np.max(np.diag(gram))) * bnorm if n else 1.0

    def resid(w: np.ndarray) -> float:
        return float(np.sqrt(max(bb - 2 * w @ gtb + w @ gram @ w, 0.0)))

    def ls(p: np.ndarray) -> np.ndarray:
        a = gram[np.ix_(p, p)]
        try:
            return sla.solve(a, gtb[p], assume_a="pos")
        except (sla.LinAlgError, ValueError):
            return np.linalg.lstsq(a, gtb[p], rcond=None)[0]

    it = 0
    while resid(w) > tol * bnorm and it < max_iter and passive.sum() < max_active:
        it += 1
        grad = gtb - gram @ w
        grad[passive] = -np.inf
        j = int(np.argmax(grad))
        if grad[j] <= 1e-13 * scale:
            break
        passive[j] = True
        while True:
            p = np.nonzero(passive)[0]
            z = ls(p)
            if np.all(z > 0):
                w[:] = 0.0
                w[p] = z
                break
            neg = z <= 0
            alpha = np.min(w[p][neg] / (w[p][neg] - z[neg]))
            w[p] = w[p] + alpha * (z - w[p])
            passive &= w > 1e-14 * max(1.0, np.abs(w).max())
            w[~passive] = 0.0
    return w, resid(w) / bnorm
