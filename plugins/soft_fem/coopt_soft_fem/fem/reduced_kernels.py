"""The compiled kernels of the reduced model (:mod:`coopt_soft_fem.fem.reduced`): symmetric and
arrow-shaped solves, floor contact, edge frames and friction terms.

The loop-heavy, call-overhead-bound pieces of a reduced step are numba-compiled here (cached on
disk); from :data:`LARGE_BLOCK_MODES` modes on, floor contact and the friction terms are BLAS
products instead. Kept apart from the model so that each module holds one concept.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.linalg.lapack import dposv

# floating-point contraction and reassociation let LLVM vectorise the kernels' loops; no flag that
# assumes finite values (padding uses inf, and a singular solve must come out non-finite)
_FAST = {"contract", "reassoc", "nsz", "arcp"}


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _symmetric_from_upper(base: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``base + S_g`` for each row ``g`` of ``upper (G, m (m + 1) / 2)``, the upper triangle (row by row)
    of a symmetric ``S_g (m, m)``; ``base (m, m)`` symmetric. Returns ``(G, m, m)`` doubles; compiled."""
    G, m = upper.shape[0], base.shape[0]
    out = np.empty((G, m, m))
    for g in range(G):
        c = 0
        for i in range(m):
            for j in range(i, m):
                x = base[i, j] + upper[g, c]
                out[g, i, j] = x
                out[g, j, i] = x
                c += 1
    return out


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _cholesky(a: np.ndarray, c: np.ndarray) -> bool:
    """Lower Cholesky factor of a symmetric ``a (n, n)`` into the lower triangle of ``c``, compiled;
    ``False`` (``c`` partly written) where ``a`` is not positive definite or not finite."""
    n = a.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= c[j, k] * c[j, k]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        c[j, j] = d
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= c[i, k] * c[j, k]
            c[i, j] = t / d
    return True


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _forward_rows(c: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out[k] = C^-1 b[k]`` for each row of ``b (k, n)`` (``C`` lower triangular), compiled: rows, not
    columns, so that every inner product runs over contiguous memory."""
    for col in range(b.shape[0]):
        for i in range(b.shape[1]):
            t = b[col, i]
            for j in range(i):
                t -= c[i, j] * out[col, j]
            out[col, i] = t / c[i, i]


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _backward(c: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """``out = C^-T y`` (``C (n, n)`` lower triangular, ``y (n,)``), compiled."""
    n = y.shape[0]
    for i in range(n - 1, -1, -1):
        t = y[i]
        for j in range(i + 1, n):
            t -= c[j, i] * out[j]
        out[i] = t / c[i, i]


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _arrow_solve_cholesky(dblk: np.ndarray, lblk: np.ndarray, rhs_d: np.ndarray, rhs_l: np.ndarray,
                          cpl_vt: np.ndarray, cpl_u: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray]:
    """:func:`_arrow_solve`'s system by Cholesky factors ``L_g = C_g C_g^T``, compiled; ``ok`` is
    ``False`` where a leg block or the Schur complement is not positive definite (or not finite).

    With ``W = C^-1 U`` and ``y = C^-1 r_l`` per leg, ``B^T L^-1 B = V (W^T W) V^T`` and ``B^T L^-1 r_l
    = V W^T y``, and ``x_l = C^-T (y - W V^T x_d)``: about half the work of an LU elimination, no
    pivoting, and faster than batched LAPACK calls at every size measured (6 legs x 36 modes 0.23 vs
    0.49 ms, 2 x 162 modes 1.54 vs 1.75 ms, one core).

    Returns:
        ``(ok, x_d (md,), x_l (G, m))``.
    """
    G, m, r = cpl_u.shape
    md = dblk.shape[0]
    cf = np.zeros((G, m, m))
    wy = np.empty((G, r + 1, m))  # per leg, rows: W's columns, then y
    b = np.empty((r + 1, m))
    z = np.empty((r, r + 1))  # [W^T W | W^T y]
    t = np.empty((r, md))
    schur, bd = dblk.copy(), rhs_d.copy()
    xd, xl = np.empty(md), np.empty((G, m))
    for g in range(G):
        if not _cholesky(lblk[g], cf[g]):
            return False, xd, xl
        for i in range(m):
            for c in range(r):
                b[c, i] = cpl_u[g, i, c]
            b[r, i] = rhs_l[g, i]
        _forward_rows(cf[g], b, wy[g])
        w = wy[g]
        for a in range(r):
            for c in range(r + 1):
                s = 0.0
                for i in range(m):
                    s += w[a, i] * w[c, i]
                z[a, c] = s
        for a in range(r):
            for j in range(md):
                s = 0.0
                for c in range(r):
                    s += z[a, c] * cpl_vt[g, c, j]
                t[a, j] = s
        for i in range(md):
            for a in range(r):
                v = cpl_vt[g, a, i]
                for j in range(md):
                    schur[i, j] -= v * t[a, j]
                bd[i] -= v * z[a, r]
    cs = np.zeros((md, md))
    if not _cholesky(schur, cs):
        return False, xd, xl
    yd = np.empty((1, md))
    _forward_rows(cs, bd.reshape(1, md), yd)
    _backward(cs, yd[0], xd)
    vx, y = np.empty(r), np.empty(m)
    for g in range(G):
        w = wy[g]
        for a in range(r):
            s = 0.0
            for j in range(md):
                s += cpl_vt[g, a, j] * xd[j]
            vx[a] = s
        for i in range(m):
            s = w[r, i]
            for a in range(r):
                s -= w[a, i] * vx[a]
            y[i] = s
        _backward(cf[g], y, xl[g])
    return True, xd, xl


def _arrow_solve(dblk: np.ndarray, lblk: np.ndarray, rhs_d: np.ndarray, rhs_l: np.ndarray, cpl_t: np.ndarray,
                 cpl_u: np.ndarray, cpl_vt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Block elimination of the arrow-shaped step system (see :meth:`ReducedModel._solve`).

    ``[[D, B^T], [B, L]] [x_d; x_l] = [r_d; r_l]`` with the disk block ``D (md, md)``, the
    per-leg blocks ``L (G, m, m)`` and the coupling ``B = U V^T``, ``cpl_t = B^T (G, md, m)``,
    ``cpl_u = U (G, m, r)``, ``cpl_vt = V^T (G, r, md)``; all blocks symmetric. By compiled Cholesky
    (:func:`_arrow_solve_cholesky`; the step's blocks are positive definite in practice), by LAPACK
    with LU for the blocks that are not (:func:`_arrow_solve_lapack`) where that fails.

    Returns:
        ``(x_d (md,), x_l (G, m))``, non-finite where a block is singular.
    """
    ok, xd, xl = _arrow_solve_cholesky(dblk, lblk, rhs_d, rhs_l, cpl_vt, cpl_u)
    return (xd, xl) if ok else _arrow_solve_lapack(dblk, lblk, rhs_d, rhs_l, cpl_t, cpl_u, cpl_vt)


# Modes from which BLAS products beat the compiled loops (measured, 6 legs, one core): of _friction_terms
# 36 modes 0.75x, 139 modes 2.0x; of _floor_contact 36 modes 0.35x, 139 modes 1.0x, 162 modes on the
# refined mesh (882 contact nodes a leg, ~90 touching) 1.9x
LARGE_BLOCK_MODES = 48


def _symmetric_solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a^-1 b`` for a batch of symmetric matrices ``a (G, n, n)``, ``b (G, n, k)``: by Cholesky
    (LAPACK ``dposv``, half the work of LU), by LU for a block that is not positive definite.

    Raises:
        numpy.linalg.LinAlgError: a block is singular.
    """
    out = np.empty(b.shape)
    for g in range(a.shape[0]):
        _, x, info = dposv(a[g], b[g])
        out[g] = x if info == 0 else np.linalg.solve(a[g], b[g])
    return out


def _arrow_solve_lapack(dblk: np.ndarray, lblk: np.ndarray, rhs_d: np.ndarray, rhs_l: np.ndarray,
                        cpl_t: np.ndarray, cpl_u: np.ndarray, cpl_vt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_arrow_solve` by batched LAPACK solves (same arguments and results): Cholesky, LU for a
    block that is not positive definite; a singular block gives non-finite results."""
    r = cpl_u.shape[2]
    try:
        ys = _symmetric_solve(lblk, np.concatenate([cpl_u, rhs_l[:, :, None]], axis=2))  # L^-1 [U | r_l]
        vuy = np.matmul(cpl_t, ys)  # B^T L^-1 [U | r_l]
        schur = dblk - np.matmul(vuy[:, :, :r], cpl_vt).sum(axis=0)
        xd = _symmetric_solve(schur[None], (rhs_d - vuy[:, :, r].sum(axis=0))[None, :, None])[0, :, 0]
    except np.linalg.LinAlgError:
        return np.full(dblk.shape[0], np.nan), np.full(rhs_l.shape, np.nan)
    xl = ys[:, :, r] - np.matmul(ys[:, :, :r], np.matmul(cpl_vt, xd)[:, :, None])[:, :, 0]
    return xd, xl


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _floor_contact(q: np.ndarray, qd: np.ndarray, index: np.ndarray, phz: np.ndarray, phxy: np.ndarray,
                   rest_z: np.ndarray, qq: np.ndarray, floor_z: float, stiffness: float, damping: float, h: float):
    """Normal floor contact of the padded part stack (see :meth:`_Contact.normal`), compiled.

    Stores the stacked ``[q, qd]`` of every part in ``qq (P, m, 2)``, finds the nodes below the floor
    (in node order, per part) and assembles their terms; rows past a part's ``k`` touching nodes are
    zero (zero normal force, hence no friction).

    Returns:
        ``(k_max, force (P, m), h Cz + h^2 Kz (P, m, m), xy rows (P, 2 k_max, m), fn (P, k_max),
        v0 (P, k_max, 2))``. ``force`` is the penalty force only: the step's right-hand side takes
        ``h f - (h Cz + h^2 Kz) qd``, whose ``- h Cz qd`` is the damping force at the current velocity
        (as for Rayleigh damping), so adding ``- Cz qd`` to ``f`` as well would count it twice.
    """
    P, n, m = phz.shape
    z = np.empty((P, n))
    counts = np.zeros(P, dtype=np.int64)
    for p in range(P):
        for j in range(m):
            qq[p, j, 0], qq[p, j, 1] = q[index[p, j]], qd[index[p, j]]
        for i in range(n):
            zi = rest_z[p, i]
            for j in range(m):
                zi += phz[p, i, j] * qq[p, j, 0]
            z[p, i] = zi
            counts[p] += zi < floor_z
    kmax = counts.max()
    rxy, fn, v0 = np.zeros((P, 2 * kmax, m)), np.zeros((P, kmax)), np.zeros((P, kmax, 2))
    force, kmat = np.zeros((P, m)), np.zeros((P, m, m))
    # stiffness and damping are both constant on the touching nodes
    scale = h * h + h * damping / stiffness if stiffness > 0 else h
    weight = stiffness if stiffness > 0 else damping
    for p in range(P):
        c = 0
        for i in range(n):
            if not z[p, i] < floor_z:
                continue
            fn[p, c] = max(-stiffness * (z[p, i] - floor_z), 0.0)
            for a in range(m):
                force[p, a] += phz[p, i, a] * fn[p, c]
                for b in range(m):
                    kmat[p, a, b] += phz[p, i, a] * (weight * phz[p, i, b])
            for d in range(2):
                vd = 0.0
                for j in range(m):
                    rxy[p, 2 * c + d, j] = phxy[p, i, d, j]
                    vd += phxy[p, i, d, j] * qq[p, j, 1]
                v0[p, c, d] = vd
            c += 1
        for a in range(m):
            for b in range(m):
                kmat[p, a, b] *= scale
    return kmax, force, kmat, rxy, fn, v0


def _floor_contact_blas(q: np.ndarray, qd: np.ndarray, index: np.ndarray, phz: np.ndarray, phxy: np.ndarray,
                        rest_z: np.ndarray, qq: np.ndarray, floor_z: float, stiffness: float, damping: float,
                        h: float):
    """:func:`_floor_contact` by BLAS products (same arguments and results): heights and vertical
    speeds of all candidate nodes in one batched product, then per part the products over its touching
    nodes' rows only."""
    P, _, m = phz.shape
    qq[:, :, 0], qq[:, :, 1] = q[index], qd[index]
    z = np.matmul(phz, qq[:, :, 0:1])[:, :, 0] + rest_z  # (P, n) heights
    touching = [np.flatnonzero(z[p] < floor_z) for p in range(P)]
    kmax = max(len(t) for t in touching)
    rxy, fn, v0 = np.zeros((P, 2 * kmax, m)), np.zeros((P, kmax)), np.zeros((P, kmax, 2))
    force, kmat = np.zeros((P, m)), np.zeros((P, m, m))
    scale = h * h + h * damping / stiffness if stiffness > 0 else h
    weight = stiffness if stiffness > 0 else damping
    for p, nodes in enumerate(touching):
        k = len(nodes)
        if not k:
            continue
        rows = phz[p, nodes]  # (k, m)
        fn[p, :k] = np.maximum(-stiffness * (z[p, nodes] - floor_z), 0.0)
        force[p] = fn[p, :k] @ rows
        kmat[p] = (scale * weight) * (rows.T @ rows)
        xy = phxy[p, nodes]  # (k, 2, m)
        rxy[p, : 2 * k] = xy.reshape(2 * k, m)
        v0[p, :k] = xy @ qq[p, :, 1]
    return kmax, force, kmat, rxy, fn, v0


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _frames_from_edges(edges: np.ndarray, frames: np.ndarray) -> None:
    """Edge frames ``F^T`` (rows ``a``, ``d = c x a``, ``c``) of elements from their edges, compiled.

    ``edges (N, 6)`` holds per element the edges ``e1``, ``e2``; ``a = e1 / |e1|``, ``c = (a x e2) /
    |a x e2|``. Writes ``frames (N, 9)``.
    """
    for e in range(edges.shape[0]):
        a0, a1, a2 = edges[e, 0], edges[e, 1], edges[e, 2]
        b0, b1, b2 = edges[e, 3], edges[e, 4], edges[e, 5]
        na = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        a0, a1, a2 = a0 / na, a1 / na, a2 / na
        c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
        nc = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        c0, c1, c2 = c0 / nc, c1 / nc, c2 / nc
        f = frames[e]
        f[0], f[1], f[2] = a0, a1, a2
        f[3], f[4], f[5] = c1 * a2 - c2 * a1, c2 * a0 - c0 * a2, c0 * a1 - c1 * a0
        f[6], f[7], f[8] = c0, c1, c2


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _friction_terms(rxy: np.ndarray, hess: np.ndarray, g: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Friction tangent ``C = sum_n [x_n; y_n]^T H_n [x_n; y_n] (P, m, m)`` and ``C qd + sum_n [x_n; y_n]^T g_n
    (P, m)``, compiled.

    ``rxy (P, 2k, m)`` holds the x and y rows of each part's touching nodes, ``hess (P, k, 3)`` their
    symmetric 2 x 2 tangents ``(H_xx, H_xy, H_yy)`` (times the step; a viscous coefficient ``c`` is
    ``(c, 0, c)``), ``g (P, 2k)`` forces on their x and y rows (times the step), ``qd (P, m)`` the stacked
    velocities. Cross terms are skipped where ``H_xy = 0``.
    """
    P, k2, m = rxy.shape
    ct, ctq = np.zeros((P, m, m)), np.zeros((P, m))
    for p in range(P):
        for r in range(k2):
            n = r // 2
            cn = hess[p, n, 0] if r % 2 == 0 else hess[p, n, 2]
            if cn != 0.0:
                for a in range(m):  # C is symmetric: rows in the inner loop keep the writes contiguous
                    w = cn * rxy[p, r, a]
                    for b in range(m):
                        ct[p, a, b] += w * rxy[p, r, b]
            cxy = hess[p, n, 1]
            if r % 2 == 0 and cxy != 0.0:
                for a in range(m):
                    wx, wy = cxy * rxy[p, r, a], cxy * rxy[p, r + 1, a]
                    for b in range(m):
                        ct[p, a, b] += wx * rxy[p, r + 1, b] + wy * rxy[p, r, b]
        for a in range(m):
            t = 0.0
            for b in range(m):
                t += ct[p, a, b] * qd[p, b]
            for r in range(k2):
                t += rxy[p, r, a] * g[p, r]
            ctq[p, a] = t
    return ct, ctq


def _friction_terms_blas(rxy: np.ndarray, hess: np.ndarray, g: np.ndarray,
                         qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_friction_terms` as BLAS products (same arguments and results): of each part's rows scaled by
    ``sqrt(c)`` where every tangent is viscous (``H_xy = 0``, ``H_xx = H_yy = c >= 0``), else ``R^T (H R)``."""
    # a part's padding rows (zero tangent) are left out: parts touch at very different node counts
    nonzero = np.any(hess != 0.0, axis=2)
    used = [int(np.flatnonzero(cp)[-1]) + 1 if cp.any() else 0 for cp in nonzero]
    viscous = not np.any(hess[:, :, 1]) and np.array_equal(hess[:, :, 0], hess[:, :, 2])
    P, k2, m = rxy.shape
    ct = np.zeros((P, m, m))
    for p, k in enumerate(used):
        if not k:
            continue
        rows = rxy[p, : 2 * k]
        if viscous:
            w = rows * np.sqrt(np.repeat(hess[p, :k, 0], 2))[:, None]
            ct[p] = w.T @ w
        else:
            x, y = rows[0::2], rows[1::2]
            hr = np.empty_like(rows)
            hr[0::2] = hess[p, :k, 0, None] * x + hess[p, :k, 1, None] * y
            hr[1::2] = hess[p, :k, 1, None] * x + hess[p, :k, 2, None] * y
            ct[p] = rows.T @ hr
    ctq = np.matmul(ct, qd[:, :, None])[:, :, 0]
    if np.any(g):
        ctq += np.matmul(g[:, None, :], rxy)[:, 0, :]
    return ct, ctq
