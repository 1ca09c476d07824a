"""ECSW hyperreduction: a weighted subset of elements whose reduced forces match all elements'.

Training forces are measured in an energy norm: each training state's reduced force block is
scaled by ``K_r^{-1/2}`` (``K_r`` the reduced rest stiffness). Matching raw forces met the force
tolerance yet let trajectories drift by tens of percent; the energy norm weighs soft modes, which
dominate the motion, as much as stiff ones.
"""

from __future__ import annotations

import numpy as np

from coopt_core.errors import ConfigError
from coopt_soft_fem.fem.elements import elastic_forces, element_data
from coopt_soft_fem.fem.mesh import TetMesh
from coopt_soft_fem.reduction.nnls import nnls_tol


def mesh_elements(mesh: TetMesh):
    """Rest element data of a mesh in its own frame."""
    young = np.array([m.young for m in mesh.materials])[mesh.material]
    nu = np.array([m.poisson for m in mesh.materials])[mesh.material]
    return element_data(mesh.nodes[mesh.tets], young, nu)


def reduced_rest_stiffness(mesh: TetMesh, basis: np.ndarray) -> np.ndarray:
    """``Phi^T K_0 Phi`` for the rest stiffness ``K_0``."""
    data = mesh_elements(mesh)
    pe = basis[mesh.tets].reshape(mesh.num_tets, 12, -1)
    return np.einsum("eim,eij,ejn->mn", pe, data.stiffness, pe, optimize=True)


def ecsw(mesh: TetMesh, basis: np.ndarray, snapshots: np.ndarray, tol: float, energy_norm: bool = True,
         max_snapshots: int = 120) -> tuple[np.ndarray, np.ndarray, float]:
    """Select elements and weights.

    Args:
        mesh: The part's mesh.
        basis: ``(n, 3, m)`` orthonormal basis.
        snapshots: ``(S, n, 3)`` positions in the part frame (projected onto the basis here).
        tol: Relative residual at which the greedy NNLS stops.
        energy_norm: Scale each state's force block by ``K_r^{-1/2}``.
        max_snapshots: Use at most this many states (evenly subsampled).

    Returns:
        ``(elements, weights, relative residual)``.
    """
    if not 0.0 <= tol < 1.0:
        raise ConfigError(f"ECSW tolerance must lie in [0, 1); got {tol!r}.")
    if len(snapshots) > max_snapshots:
        snapshots = snapshots[np.linspace(0, len(snapshots) - 1, max_snapshots).round().astype(int)]
    data = mesh_elements(mesh)
    m = basis.shape[2]
    pe = basis[mesh.tets]  # (ne, 4, 3, m)
    if energy_norm:
        kr = reduced_rest_stiffness(mesh, basis)
        lam, vec = np.linalg.eigh(0.5 * (kr + kr.T))
        floor = 1e-8 * lam.max()
        scale = vec @ np.diag(1.0 / np.sqrt(np.maximum(lam, floor))) @ vec.T
    else:
        scale = np.eye(m)
    flat = basis.reshape(-1, m)
    blocks = []
    for x in snapshots:
        q = flat.T @ (x - mesh.nodes).ravel()
        xt = mesh.nodes + (flat @ q).reshape(-1, 3)
        fe, _ = elastic_forces(xt[mesh.tets], data)
        contrib = np.einsum("eaim,eai->me", pe, fe)  # (m, ne)
        blocks.append(scale @ contrib)
    g = np.vstack(blocks)
    b = g.sum(axis=1)
    w, res = nnls_tol(g, b, tol)
    keep = np.nonzero(w > 0)[0]
    return keep, w[keep], res
