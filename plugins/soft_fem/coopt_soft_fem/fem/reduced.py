"""Reduced-order model: every part moves in its (rotated) POD basis, forces from ECSW elements.

World positions of part ``p`` are ``x = R_p (X + Phi q_p) + t_p``: its part basis rotated into
place (the thesis's modular reduction). Elastic and pressure forces are objective, so they are
evaluated in the part's own frame, batched over all parts that share a reduction (e.g. every leg);
gravity, floor contact and ties use the rotated bases. The same linearised implicit Euler step as
:class:`~coopt_soft_fem.fem.model.FullModel` is Galerkin-projected.

Cost scales with sampled elements x modes, never with the mesh: per sampled element the reduced
rows ``Q_e = sqrt(w) S^T R^T Phi_e`` (``S S^T = K_e``) are ``T_e Phi_e`` with ``T_e`` (6 x 12) linear
in the element's current edge frame (:class:`_Group`); the edge frames of all groups are computed in
one pass (:class:`_EdgeFrames`). The elastic force is ``-Q^T (Q q + c)`` (the strains ``Q q + c``
first) and the tangent ``Q^T Q``. Pressure forces are exactly quadratic in ``q`` (the
chamber volume is cubic), so they come from precomputed reduced tensors too. Contact and friction
of all parts are one padded stack (:class:`_Contact`) working on the compressed rows of the nodes
touching the floor only. The system matrix is kept as per-part blocks; when every tie joins part 0
(the disk) to another part it is arrow-shaped and solved by block elimination. Tangents of elastic
and pressure forces are refreshed every ``params.tangent_every`` steps. The loop-heavy,
call-overhead-bound pieces (edge frames, floor contact, friction terms, the arrow solve by Cholesky
factors) are numba-compiled kernels (:mod:`coopt_soft_fem.fem.reduced_kernels`); from
:data:`LARGE_BLOCK_MODES` modes on, floor contact and the
friction terms are BLAS products. The precomputed element rows take ``66 m`` floats per sampled
element (``m`` modes; ``15 m`` where they come from edge differences, :func:`rows_from_edges`), in
single precision for reduced bases by default (``SimParams.row_precision``; the pressure tensor too,
``m^2 (m + 1) / 2`` floats): trivial for real reductions, large for :meth:`PartReduction.identity` of
a big mesh.

(About 600 lines on purpose: the element groups, the contact stack and the model share one layout of
reduced coordinates, and each piece is only meaningful with the others; the compiled kernels, which
are not, live in their own module.)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg as sla

from coopt_core.batch import snapshot_part
from coopt_core.errors import ConfigError, did_you_mean
from coopt_soft_fem.fem.contact import friction_schedule, newton_friction
from coopt_soft_fem.fem.elements import element_data
from coopt_soft_fem.fem.model import ModelBase, restored_array
from coopt_soft_fem.fem.pressure import pressure_forces, pressure_jacobian_blocks
from coopt_soft_fem.fem.reduced_kernels import (
    LARGE_BLOCK_MODES,
    _arrow_solve,
    _floor_contact,
    _floor_contact_blas,
    _frames_from_edges,
    _friction_terms,
    _friction_terms_blas,
    _symmetric_from_upper,
)
from coopt_soft_fem.fem.scene import Scene
from coopt_soft_fem.threads import one_blas_thread

_PRESSURE_TERMS: dict[int, tuple] = {}

# Element rows from edge differences (two products, 1/6 of the data) beat the precomputed rows (one
# product) once those no longer stay in cache, for fewer than 6 parts (one core, float32, ms,
# precomputed / from edges; bench/soft_fem/step_costs.py prints both): 162 modes / 613 elements
# (21.6 MB), 2 parts 2.03 / 1.11; 139 / 614 (18.6 MB), 2 parts 2.20 / 1.00, 4 parts 2.73 / 2.48,
# 6 parts 3.00 / 2.97; 36 / 147 (1.2 MB), 2 parts 0.087 / 0.134
EDGE_ROWS_MIN_BYTES = 8_000_000
EDGE_ROWS_MAX_PARTS = 4


def rows_from_edges(parts: int, elements: int, modes: int, itemsize: int) -> bool:
    """Whether a group of ``parts`` parts forms its element rows from edge differences (else from
    ``elements x 54 (modes + 1)`` precomputed rows of ``itemsize`` bytes)."""
    return parts <= EDGE_ROWS_MAX_PARTS and elements * 54 * (modes + 1) * itemsize > EDGE_ROWS_MIN_BYTES

ROW_PRECISIONS = ("auto", "single", "double")  # SimParams.row_precision


def check_row_precision(value: str, key: str = "row_precision") -> None:
    """Raise :class:`ConfigError` unless ``value`` is one of :data:`ROW_PRECISIONS` (``key`` names it)."""
    if value not in ROW_PRECISIONS:
        raise ConfigError(f"{key} {value!r} is not a precision.{did_you_mean(value, ROW_PRECISIONS)} "
                          f"Valid options: {', '.join(ROW_PRECISIONS)}.")


def _row_dtype(precision: str, num_modes: int, num_nodes: int) -> type:
    """Element-row dtype of a part: ``"auto"`` is single precision for a reduced basis and double
    for a full one (``3 n`` modes), whose single-node columns leave a large rigid translation for
    the single-precision rows to cancel."""
    if precision == "auto":
        return np.float32 if num_modes < 3 * num_nodes else np.float64
    return np.float32 if precision == "single" else np.float64


def _pressure_terms(red, faces: np.ndarray, phi_c: np.ndarray, rest_c: np.ndarray):
    """``(f0, K0, K1)`` of the reduced unit-pressure force ``f(q) = f0 - K0 q - (q @ K1).reshape(m, m) q / 2``.

    ``-Phi^T H(X + Phi q) Phi = K0 + (q @ K1).reshape(m, m)`` is its tangent (``H`` the chamber
    volume's Hessian, linear in the positions), so both are exact; computed once per reduction and
    cached.
    """
    key = id(red)
    hit = _PRESSURE_TERMS.get(key)
    if hit is not None and hit[0] is red:
        return hit[1:]
    m = phi_c.shape[2]

    def term(y: np.ndarray) -> np.ndarray:
        if not len(faces):
            return np.zeros((m, m))
        rows, cols, blocks = pressure_jacobian_blocks(y, faces, np.ones(len(faces)))
        jphi = np.zeros_like(phi_c)
        np.add.at(jphi, rows, np.einsum("kij,kjm->kim", blocks, phi_c[cols]))
        return -np.einsum("nim,nik->mk", phi_c, jphi)

    f0 = (np.einsum("nim,ni->m", phi_c, pressure_forces(rest_c, faces, np.ones(len(faces))))
          if len(faces) else np.zeros(m))
    k0 = term(rest_c)
    k1 = np.stack([term(phi_c[:, :, j]) for j in range(m)]).reshape(m, m * m)
    _PRESSURE_TERMS[key] = (red, f0, k0, k1)
    return f0, k0, k1


class _EdgeFrames:
    """Current edge frames of the sampled elements of several groups, computed in one pass.

    Every group's element edges come from one matrix product into an ``(N, 6)`` buffer (``N`` =
    parts x elements over all groups), then one compiled pass (:func:`_frames_from_edges`) gives
    the frames ``F`` (columns ``a``, ``d``, ``c``), which come back per group as ``(G, ns, 3, 3)``
    holding ``F^T``.
    """

    def __init__(self, groups: list[_Group]) -> None:
        sizes = [grp.G * grp.ns for grp in groups]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        n = int(offsets[-1])
        self.groups = groups
        self.edges = np.empty((n, 6))
        self.frames = np.empty((n, 9))
        spans = list(zip(groups, offsets, sizes))
        self.edge_out = [self.edges[o : o + s].reshape(grp.G, -1) for grp, o, s in spans]
        self.frame_out = [self.frames[o : o + s].reshape(grp.G, grp.ns, 3, 3) for grp, o, s in spans]

    def compute(self, qs: list[np.ndarray]) -> list[np.ndarray]:
        """Frames ``F^T (G, ns, 3, 3)`` of every group at reduced coordinates ``qs[k] (G_k, m_k)``."""
        for grp, q, out in zip(self.groups, qs, self.edge_out):
            grp.q_aug[:, : grp.m] = q
            np.matmul(grp.q_aug, grp.edge_rows, out=out)
        _frames_from_edges(self.edges, self.frames)
        return self.frame_out


class _Group:
    """Parts sharing one mesh and reduction, simulated together (``G`` parts, ``m`` modes each)."""

    def __init__(self, parts: list, idx: np.ndarray, gravity: np.ndarray, precision: str = "double") -> None:
        first = parts[0]
        self.dtype = _row_dtype(precision, first.reduction.num_modes, first.mesh.num_nodes)  # of the element rows
        red, mesh = first.reduction, first.mesh
        self.parts = parts
        self.idx = idx  # (G, m) positions in the global coordinate vector
        self.G, self.m = idx.shape
        m = self.m
        phi = np.asarray(red.basis, dtype=float)
        self.phi = phi
        self.rest = mesh.nodes
        self.rot = np.stack([np.asarray(p.rotation, dtype=float) for p in parts])
        self.trans = np.stack([np.asarray(p.translation, dtype=float) for p in parts])
        mass = mesh.lumped_masses()
        self.mass_r = np.einsum("n,nim,nik->mk", mass, phi, phi, optimize=True)
        g_local = np.einsum("gji,j->gi", self.rot, gravity)  # R^T g per part
        self.grav_r = np.einsum("nim,n,gi->gm", phi, mass, g_local, optimize=True)
        self._setup_elements(red, mesh, phi)
        self.regulator = np.array([p.regulator for p in parts])
        self.reg_index = np.maximum(self.regulator, 0)
        self.reg_on = (self.regulator >= 0).astype(float)
        faces = mesh.chamber_faces if np.any(self.regulator >= 0) else np.zeros((0, 3), dtype=np.int64)
        cn = np.unique(faces)
        remap = -np.ones(mesh.num_nodes, dtype=np.int64)
        remap[cn] = np.arange(cn.size)
        self.has_pressure = len(faces) > 0
        if self.has_pressure:  # (m, m^2)-sized tensors: skipped for parts without chambers (the disk)
            self.fp0, self.kp0, kp1 = _pressure_terms(red, remap[faces], phi[cn], mesh.nodes[cn])
            # each slice of K1 is symmetric (a volume's third derivatives), so only its upper triangle
            # is kept, in the rows' precision: streaming this tensor is the memory-bound part of the force
            upper = np.triu_indices(m)
            self.kp1 = np.ascontiguousarray(kp1.reshape(m, m, m)[:, upper[0], upper[1]], dtype=self.dtype)
        sn = mesh.node_sets.get("contact", np.zeros(0, dtype=np.int64))
        self.n_contact = len(sn)
        phi_s = np.einsum("gij,njm->gnim", self.rot, phi[sn])  # world-rotated contact rows
        self.phi_s2 = np.ascontiguousarray(phi_s.reshape(self.G, -1, m))
        self.row_norm = float(np.linalg.norm(phi[sn], ord=2, axis=(1, 2)).max()) if len(sn) else 0.0
        self.node_norm = float(np.linalg.norm(phi, ord=2, axis=(1, 2)).max())  # max_n |Phi_n|, any node
        self.phz = np.ascontiguousarray(phi_s[:, :, 2, :])
        self.phxy = np.ascontiguousarray(phi_s[:, :, :2, :])
        self.rest_sz = (np.einsum("gj,nj->gn", self.rot[:, 2, :], mesh.nodes[sn]) + self.trans[:, 2:3])
        self.mean_phi = phi.mean(axis=0)
        self.mean_rest = mesh.nodes.mean(axis=0)
        self.kel = None
        self.kpu = None
        self._frames: _EdgeFrames | None = None

    def _setup_elements(self, red, mesh, phi: np.ndarray) -> None:
        """Per sampled element: the frame-linear element rows and the edge rows.

        ``Q_e = sqrt(w) S^T R^T Phi_e`` with ``R = F F0^T`` (current and rest edge frames) is
        ``T_e [Phi_e]`` where ``T_e = sqrt(w) S^T (I_4 x R^T)``, a ``(6, 12)`` matrix linear in ``F``:
        ``T_e[r, (a, i)] = sum_c S'_e[r, a, c] F_ic``, ``S'_e = sqrt(w) S^T F0`` precomputed. The rest
        positions ride along as basis column ``m`` (``c_e = T_e X_e - sqrt(w) S^T X_e``). What is
        kept is the product ``P_e[(c, i), (r, mode)]`` of ``S'_e`` and ``[Phi_e | X_e]`` (one
        ``(G, 9) x (9, 6 (m + 1))`` product per element for all parts of the group). It is formed in
        double precision, where ``S'_e`` cancels the translations (the absolute rest coordinates and
        the translation modes), so single-precision rows lose nothing to cancellation. Where those
        products would be large (:func:`rows_from_edges`), what is kept instead is ``S'_e`` of nodes
        1-3 and the edge differences ``[Phi_e | X_e]_a - [Phi_e | X_e]_0`` (formed in double precision,
        which cancels the translations the same way): two smaller products per step, 1/6 of the data.
        """
        el = np.asarray(red.elements)
        tets = mesh.tets[el]
        young = np.array([mat.young for mat in mesh.materials])[mesh.material[el]]
        nu = np.array([mat.poisson for mat in mesh.materials])[mesh.material[el]]
        rest_e = mesh.nodes[tets]
        base = element_data(rest_e, young, nu)
        ns, m = len(el), self.m
        self.ns = ns
        sw = np.sqrt(np.asarray(red.weights, dtype=float))
        s4 = base.sqrt_stiffness.reshape(ns, 4, 3, 6)  # S[3a+k, r]
        phi_e = phi[tets]  # (ns, 4, 3, m)
        sf = np.einsum("e,eakr,ekc->erac", sw, s4, base.rest_frame)  # S'[e, r, a, c]
        rows = np.concatenate([phi_e, rest_e[..., None]], axis=3)  # (e, a, i, mode | rest)
        self.P = self.S_edges = self.E = None
        if rows_from_edges(self.G, ns, m, np.dtype(self.dtype).itemsize):
            # S' annihilates translations (sum_a S'[e, r, a, c] = 0), so node a's rows enter as the
            # edge differences to node 0: Q_e = T'_e (6 x 9) E_e, T'_e linear in F from S'[e, r, 1:, c]
            self.S_edges = np.ascontiguousarray(sf[:, :, 1:, :], dtype=self.dtype)  # (e, r, edge, c)
            self.E = np.ascontiguousarray((rows[:, 1:] - rows[:, :1]).reshape(ns, 9, m + 1), dtype=self.dtype)
            self._tbuf = np.empty((ns, self.G, 18, 3), dtype=self.dtype)
        else:
            self.P = np.ascontiguousarray(np.einsum("erac,eaim->ecirm", sf, rows).reshape(ns, 9, 6 * (m + 1)),
                                          dtype=self.dtype)
        self.SX = np.einsum("e,eakr,eak->er", sw, s4, rest_e).astype(self.dtype)
        edges = np.empty((m + 1, ns, 2, 3))  # (mode | rest, element, edge, component)
        edges[:m] = (phi_e[:, 1:3] - phi_e[:, :1]).transpose(3, 0, 1, 2)
        edges[m] = rest_e[:, 1:3] - rest_e[:, :1]
        self.edge_rows = np.ascontiguousarray(edges.reshape(m + 1, ns * 6))
        self.q_aug = np.ones((self.G, m + 1))  # [q | 1]: the rest edges ride on the constant column
        self._qbuf = np.empty((self.G, ns, 6, m + 1), dtype=self.dtype)

    def world_rows(self, g: int, node: int) -> tuple[np.ndarray, np.ndarray]:
        """``(rest position, basis rows (3, m))`` of a node of part ``g`` in the world frame."""
        return self.rot[g] @ self.rest[node] + self.trans[g], self.rot[g] @ self.phi[node]

    def positions(self, g: int, q: np.ndarray) -> np.ndarray:
        """World node positions of part ``g`` at reduced coordinates ``q``."""
        local = self.rest + self.phi @ q
        return local @ self.rot[g].T + self.trans[g]

    def frames(self, q: np.ndarray) -> np.ndarray:
        """Current edge frames ``F^T (G, ns, 3, 3)`` of the sampled elements (see :class:`_EdgeFrames`)."""
        if self._frames is None:
            self._frames = _EdgeFrames([self])
        return self._frames.compute([q])[0]

    def pressures(self, p: np.ndarray) -> np.ndarray:
        """Chamber pressure of each part from the regulator pressures ``p`` (0 without a regulator)."""
        return p[self.reg_index] * self.reg_on

    def element_rows(self, frames: np.ndarray) -> np.ndarray:
        """The rows ``[Q | c]`` of every part at edge frames ``frames`` (``F^T (G, ns, 3, 3)``), as
        ``(G, 6 ns, m + 1)`` (one buffer, overwritten by the next call)."""
        G, ns, m = self.G, self.ns, self.m
        # straight into the (G, ns, 6, m + 1) layout: one (6 ns, m + 1) matrix per part
        if self.E is None:
            np.matmul(frames.reshape(G, ns, 9).transpose(1, 0, 2).astype(self.dtype, copy=False), self.P,
                      out=self._qbuf.reshape(G, ns, -1).transpose(1, 0, 2))
        else:
            np.matmul(self.S_edges.reshape(ns, 1, 18, 3), frames.transpose(1, 0, 2, 3).astype(self.dtype, copy=False),
                      out=self._tbuf)
            np.matmul(self._tbuf.reshape(ns, G, 6, 9), self.E[:, None], out=self._qbuf.transpose(1, 0, 2, 3))
        self._qbuf[..., m] -= self.SX
        return self._qbuf.reshape(G, ns * 6, m + 1)

    def internal(self, q: np.ndarray, p_part: np.ndarray, refresh: bool, frames: np.ndarray | None = None):
        """Elastic + pressure generalized forces ``(G, m)`` and tangents (refreshed if asked).

        Args:
            q: Reduced coordinates ``(G, m)``.
            p_part: Chamber pressure of each part ``(G,)``.
            refresh: Recompute the tangents (else the last ones are returned).
            frames: Edge frames at ``q`` from :class:`_EdgeFrames`, which also stores ``[q | 1]`` in
                ``q_aug`` (computed here if not given).

        Returns:
            ``(f (G, m), elastic tangent (G, m, m), pressure tangent (G, m, m) or None)``.
        """
        m = self.m
        if frames is None:
            frames = self.frames(q)  # also sets q_aug
        qc = self.element_rows(frames)
        qa = self.q_aug.astype(self.dtype)[:, :, None]  # (G, m + 1, 1): [q | 1]
        # f = -Q^T (Q q + c): the strains Q q + c first (through Q^T Q, f would lose them to cancellation)
        f = -np.matmul(qc[:, :, :m].transpose(0, 2, 1), np.matmul(qc, qa))[:, :, 0].astype(float)
        if refresh or self.kel is None:
            self.kel = np.matmul(qc[:, :, :m].transpose(0, 2, 1), qc[:, :, :m]).astype(float)  # Q^T Q
        kp = None
        if self.has_pressure:
            know = _symmetric_from_upper(self.kp0, q.astype(self.dtype) @ self.kp1)  # K0 + (q @ K1)
            fp = self.fp0[None] - 0.5 * np.matmul(self.kp0[None] + know, q[:, :, None])[:, :, 0]
            f += fp * p_part[:, None]
            if refresh or self.kpu is None:
                self.kpu = know
            kp = self.kpu * p_part[:, None, None]
        return f, self.kel, kp


class _Contact:
    """Floor contact of the contact nodes of all parts, stacked into one padded problem.

    Every part with contact nodes (all groups, in group order) is a row of ``(P, n, m)`` stacks of
    world-rotated basis rows; fewer nodes or modes are padded with zero rows and columns (padding
    nodes at infinite height), so normal contact of the whole robot is one compiled pass
    (:func:`_floor_contact`; BLAS products for large bases) and its friction terms another
    (:func:`_friction_terms`). Only the compressed rows of the nodes below the floor enter the step.
    """

    def __init__(self, groups: list[_Group]) -> None:
        members = [(gi, grp) for gi, grp in enumerate(groups) if grp.n_contact]
        self.P = sum(grp.G for _, grp in members)
        self.m = max((grp.m for _, grp in members), default=0)
        n = max((grp.n_contact for _, grp in members), default=0)
        self.phz = np.zeros((self.P, n, self.m))
        self.phxy = np.zeros((self.P, n, 2, self.m))
        self.rest_z = np.full((self.P, n), np.inf)
        self.index = np.zeros((self.P, self.m), dtype=np.int64)  # global coordinate of each stacked mode
        self.spans: dict[int, tuple[slice, int]] = {}  # group -> (its stack rows, its modes)
        row = 0
        for gi, grp in members:
            rows, nc, m = slice(row, row + grp.G), grp.n_contact, grp.m
            self.phz[rows, :nc, :m] = grp.phz
            self.phxy[rows, :nc, :, :m] = grp.phxy
            self.rest_z[rows, :nc] = grp.rest_sz
            self.index[rows, :m] = grp.idx
            self.spans[gi] = (rows, m)
            row += grp.G
        self.qq = np.empty((self.P, self.m, 2))  # stacked [q, qd] of the current step
        self._dq = np.zeros((self.P, self.m))

    def normal(self, q: np.ndarray, qd: np.ndarray, ctp, h: float):
        """Normal contact at global coordinates ``q`` and velocities ``qd``, time step ``h``.

        Returns:
            ``None`` if no node touches, else ``(penalty force (P, m), h Cz + h^2 Kz (P, m, m), friction)``
            with ``friction = (xy rows (P, 2k, m), fn (P, k), v0 (P, k, 2))``. Rows past a part's
            touching nodes are padding with zero rows and zero normal force.
        """
        if not self.P:
            return None
        contact = _floor_contact_blas if self.m >= LARGE_BLOCK_MODES else _floor_contact
        kmax, force, kmat, rxy, fn, v0 = contact(q, qd, self.index, self.phz, self.phxy, self.rest_z, self.qq,
                                                 ctp.floor_z, ctp.stiffness, ctp.damping, h)
        return None if kmax == 0 else (force, kmat, (rxy, fn, v0))

    def stack(self, per_group: list[np.ndarray]) -> np.ndarray:
        """Per-group generalized vectors ``(G, m_g)`` as one ``(P, m)`` stack (padding zero)."""
        for gi, (rows, m) in self.spans.items():
            self._dq[rows, :m] = per_group[gi]
        return self._dq


class ReducedModel(ModelBase):
    """Reduced-order simulation of a :class:`Scene` whose parts all carry a ``reduction``.

    Args:
        scene: Parts (with reductions), attachments and parameters.
    """

    def __init__(self, scene: Scene) -> None:
        one_blas_thread()
        self.scene = scene
        prm = scene.params
        grav = np.asarray(prm.gravity, dtype=float)
        check_row_precision(prm.row_precision)
        offsets, off = [], 0
        for p in scene.parts:
            if p.reduction is None:
                raise ConfigError("A reduced model needs a reduction for every part (PartReduction.identity for none).")
            p.reduction.check_mesh(p.mesh)
            offsets.append(off)
            off += p.reduction.num_modes
        self.size = off
        self.part_slices = [slice(o, o + p.reduction.num_modes) for o, p in zip(offsets, scene.parts)]
        keys: dict[tuple[int, int], list[int]] = {}
        for i, p in enumerate(scene.parts):
            keys.setdefault((id(p.mesh), id(p.reduction)), []).append(i)
        self.groups: list[_Group] = []
        self.members: list[list[int]] = []
        self.where: list[tuple[int, int]] = [(0, 0)] * len(scene.parts)
        for members in keys.values():
            idx = np.stack([np.arange(self.part_slices[i].start, self.part_slices[i].stop) for i in members])
            gi = len(self.groups)
            self.groups.append(_Group([scene.parts[i] for i in members], idx, grav, prm.row_precision))
            self.members.append(members)
            for g, i in enumerate(members):
                self.where[i] = (gi, g)
        self.offsets = np.concatenate([[0], np.cumsum([p.mesh.num_nodes for p in scene.parts])]).astype(np.int64)
        j, d0 = self.tie_rows()
        k = prm.attach_stiffness
        self.mass_damp = [prm.dt * prm.rayleigh_mass * grp.mass_r for grp in self.groups]  # h a M
        self.set_tie_stiffness(k * j.T @ j, -k * j.T @ d0)
        self.row_norm = max(grp.row_norm for grp in self.groups)
        self.node_norm = max(grp.node_norm for grp in self.groups)
        self.frames = _EdgeFrames(self.groups)
        self.contact = _Contact(self.groups)
        self.reset()

    def tie_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The ties' stretch ``d = J q + d0`` in the reduced coordinates (3 rows per tie, world frame).

        Returns:
            ``(J (3 ties, size), d0 (3 ties,))``.
        """
        ties = self.scene.ties()
        j = np.zeros((3 * len(ties), self.size))
        d0 = np.zeros(3 * len(ties))
        for r, t in enumerate(ties):
            (ga, ia), (gb, ib) = self.where[t.part_a], self.where[t.part_b]
            xa, ja = self.groups[ga].world_rows(ia, t.node_a)
            j[3 * r : 3 * r + 3, self.part_slices[t.part_a]] += ja
            d0[3 * r : 3 * r + 3] = xa
            for nb, w in zip(t.nodes_b, t.weights_b):
                xb, jb = self.groups[gb].world_rows(ib, nb)
                j[3 * r : 3 * r + 3, self.part_slices[t.part_b]] -= w * jb
                d0[3 * r : 3 * r + 3] -= w * xb
        return j, d0

    def set_tie_stiffness(self, k_att: np.ndarray, f_att0: np.ndarray) -> None:
        """Use the tie force ``f_att0 - k_att q`` (``k_att (size, size)``; the scene's springs give
        ``k J^T J`` and ``-k J^T d0``, see :meth:`tie_rows`); recomputes the terms built from it."""
        h = self.scene.params.dt
        self.k_att, self.f_att0 = k_att, f_att0
        # per-part diagonal blocks of h^2 K_att go into the step blocks; the rest stays global
        self.tie_blocks = [h * h * k_att[grp.idx[:, :, None], grp.idx[:, None, :]] for grp in self.groups]
        self.tie_rest = h * h * k_att
        for grp in self.groups:
            self.tie_rest[grp.idx[:, :, None], grp.idx[:, None, :]] = 0.0
        self.base_blocks = [grp.mass_r + tie for grp, tie in zip(self.groups, self.tie_blocks)]
        self.f_ext0 = f_att0.copy()
        for grp in self.groups:
            self.f_ext0[grp.idx] += grp.grav_r
        self._setup_arrow()  # its coupling blocks come from k_att

    def _setup_arrow(self) -> None:
        """Use block elimination when part 0 is alone in its group, all other parts form one group
        (in order), and every tie joins part 0 to another part."""
        ties = self.scene.ties()
        n_parts = len(self.scene.parts)
        self.arrow = (n_parts > 1 and len(self.groups) == 2 and self.members[0] == [0]
                      and self.members[1] == list(range(1, n_parts))
                      and all((t.part_a == 0) != (t.part_b == 0) for t in ties))
        h2 = self.scene.params.dt ** 2
        if self.arrow:
            li, di = self.groups[1].idx, self.groups[0].idx[0]
            cpl = h2 * self.k_att[li[:, :, None], di[None, None, :]]  # (G, m, md), rank <= 3 x ties
            # low-rank coupling U V^T (few ties per leg): fewer right-hand sides in the leg solves
            u, sv, vt = np.linalg.svd(cpl, full_matrices=False)
            tol = 1e-12 * max(float(sv.max()), 1e-300) if sv.size else 0.0
            r = max(1, int((sv > tol).sum(axis=1).max())) if sv.size else 1
            self.cpl_u = np.ascontiguousarray(u[:, :, :r] * sv[:, None, :r])
            self.cpl_t = np.ascontiguousarray(cpl.transpose(0, 2, 1))  # B^T = V U^T, (G, md, m)
            self.cpl_vt = np.ascontiguousarray(vt[:, :r, :])

    def _solve(self, blocks: list[np.ndarray], rhs: list[np.ndarray]) -> list[np.ndarray]:
        """Solve the step system given per-group diagonal blocks (with their tie terms) and right sides."""
        if self.arrow:
            xd, xl = _arrow_solve(blocks[0][0], blocks[1], rhs[0][0], rhs[1], self.cpl_t, self.cpl_u, self.cpl_vt)
            return [xd[None], xl]
        a = self.tie_rest.copy()
        bvec = np.zeros(self.size)
        for grp, blk, r in zip(self.groups, blocks, rhs):
            a[grp.idx[:, :, None], grp.idx[:, None, :]] = blk
            bvec[grp.idx] = r
        x = sla.solve(a, bvec, assume_a="sym", check_finite=False)
        return [x[grp.idx] for grp in self.groups]

    def reset(self) -> None:
        """Back to rest, at time 0."""
        self.q = np.zeros(self.size)
        self.qd = np.zeros(self.size)
        self.time = 0.0
        self.unstable = False
        self.reason = ""
        self._steps = 0
        for grp in self.groups:
            grp.kel = grp.kpu = None

    def _get_state(self) -> dict[str, Any]:
        # the cached tangents too: they are recomputed only every tangent_every steps
        copy = lambda k: None if k is None else k.copy()  # noqa: E731
        return {"q": self.q.copy(), "qd": self.qd.copy(), "steps": self._steps,
                "tangents": [{"kel": copy(grp.kel), "kpu": copy(grp.kpu)} for grp in self.groups]}

    def _set_state(self, state: dict[str, Any], what: str) -> None:
        q = restored_array(state, "q", (self.size,), what)
        qd = restored_array(state, "qd", (self.size,), what)
        steps = int(snapshot_part(state, "steps", int, what))
        tangents = snapshot_part(state, "tangents", list, what)
        if len(tangents) != len(self.groups):
            raise ConfigError(f"The snapshot of {what} holds the tangents of {len(tangents)} groups of parts; this "
                              f"model has {len(self.groups)} (a snapshot of another design).")
        cached = [{key: None if snapshot_part(tan, key, (np.ndarray, type(None)), what) is None
                   else restored_array(tan, key, (grp.G, grp.m, grp.m), what) for key in ("kel", "kpu")}
                  for grp, tan in zip(self.groups, tangents)]
        self.q, self.qd, self._steps = q, qd, steps
        for grp, tan in zip(self.groups, cached):
            grp.kel, grp.kpu = tan["kel"], tan["kpu"]

    def positions(self) -> np.ndarray:
        return np.vstack([self.part_positions(i) for i in range(len(self.scene.parts))])

    def part_positions(self, i: int) -> np.ndarray:
        gi, g = self.where[i]
        grp = self.groups[gi]
        return grp.positions(g, self.q[grp.idx[g]])

    def centre(self, part: int = 0) -> np.ndarray:
        gi, g = self.where[part]
        grp = self.groups[gi]
        return grp.rot[g] @ (grp.mean_rest + grp.mean_phi @ self.q[grp.idx[g]]) + grp.trans[g]

    def _step(self, p: np.ndarray) -> tuple[bool, str]:
        prm = self.scene.params
        h, b = prm.dt, prm.rayleigh_stiffness
        refresh = self._steps % max(1, prm.tangent_every) == 0
        ctp = prm.contact
        qs = [self.q[grp.idx] for grp in self.groups]
        qds = [self.qd[grp.idx] for grp in self.groups]
        frames = self.frames.compute(qs)
        # gravity and ties: h (f_g + f_att0 - K_att q) - h^2 K_att qd, spread onto the groups
        r_ext = h * (self.f_ext0 - self.k_att @ (self.q + h * self.qd))
        con = self.contact.normal(self.q, self.qd, ctp, h)
        blocks, rhs = [], []
        for gi, grp in enumerate(self.groups):
            q, qd = qs[gi], qds[gi]
            f, kel, kp = grp.internal(q, grp.pressures(p) if grp.has_pressure else None, refresh, frames[gi])
            dh = (h * b + h * h) * kel + self.mass_damp[gi]  # h D + h^2 K of this group
            if kp is not None:
                dh += h * h * kp
            if con is not None and gi in self.contact.spans:
                rows, m = self.contact.spans[gi]
                f += con[0][rows, :m]
                dh += con[1][rows, :m, :m]
            blocks.append(self.base_blocks[gi] + dh)
            rhs.append(h * f - np.matmul(dh, qd[:, :, None])[:, :, 0] + r_ext[grp.idx])
        self._steps += 1
        dq = self._solve(blocks, rhs)
        if con is not None:
            dq = self._with_friction(blocks, rhs, con[2], dq)
        qd_new = self.qd.copy()
        for grp, d in zip(self.groups, dq):
            qd_new[grp.idx] += d
        q_new = self.q + h * qd_new
        qd2 = float(qd_new @ qd_new)
        if not np.isfinite(qd2 + float(q_new @ q_new)):
            return False, "non-finite state"
        # node speeds are checked only when the bound max_n |Phi_n| |qd| cannot rule them out
        speed = 0.0 if self.row_norm * np.sqrt(qd2) <= prm.max_speed else self._max_node_speed(qd_new)
        if speed > prm.max_speed:
            return False, f"node speed {speed:.3g} mm/s exceeds max_speed {prm.max_speed:g}"
        # a node's velocity jump, checked only when max_n |Phi_n| |dqd| cannot rule it out (as the full
        # model does; normal steps stay under 210 mm/s, a diverged linearised step is at 1e4)
        dqd = qd_new - self.qd
        if self.node_norm * np.sqrt(float(dqd @ dqd)) > prm.max_accel * h:
            jump = max(float(np.abs(np.einsum("nim,gm->gni", grp.phi, dqd[grp.idx])).max()) for grp in self.groups)
            if jump > prm.max_accel * h:
                return False, (f"a node's velocity jumped by {jump:.3g} mm/s in {h:g} s (max_accel "
                               f"{prm.max_accel:g} mm/s^2)")
        self.q, self.qd = q_new, qd_new
        return True, ""

    def _max_node_speed(self, qd: np.ndarray) -> float:
        """Fastest contact node at generalized velocities ``qd``."""
        speed = 0.0
        for grp in self.groups:
            if grp.n_contact:
                speed = max(speed, float(np.abs(np.matmul(grp.phi_s2, qd[grp.idx][:, :, None])).max()))
        return speed

    def _with_friction(self, blocks: list[np.ndarray], rhs: list[np.ndarray], fric: tuple,
                       dq: list[np.ndarray]) -> list[np.ndarray]:
        """The step's velocity change with implicit friction (:func:`friction_schedule`), from the
        frictionless solution ``dq``; ``fric = (xy rows, f_n, v0)`` of the touching nodes (stacked).

        Padded rows have ``f_n = 0``, hence a zero friction coefficient throughout.
        """
        h, ctp = self.scene.params.dt, self.scene.params.contact
        rxy, fn, v0 = fric
        qd = np.ascontiguousarray(self.contact.qq[:, :, 1])
        terms = _friction_terms_blas if self.contact.m >= LARGE_BLOCK_MODES else _friction_terms

        def slip(dq: list[np.ndarray]) -> np.ndarray:
            u = v0 + np.matmul(rxy, self.contact.stack(dq)[:, :, None]).reshape(v0.shape)
            return np.sqrt(np.einsum("pki,pki->pk", u, u)).ravel()

        zero = np.zeros(rxy.shape[:2])

        def solve(coef: np.ndarray) -> list[np.ndarray]:
            c = (h * coef).reshape(fn.shape)
            ct, ctq = terms(rxy, np.stack([c, np.zeros_like(c), c], axis=2), zero, qd)
            blk, rr = list(blocks), list(rhs)
            for gi, (rows, m) in self.contact.spans.items():
                blk[gi] = blk[gi] + ct[rows, :m, :m]
                rr[gi] = rr[gi] - ctq[rows, :m]
            return self._solve(blk, rr)

        coef = friction_schedule(lambda c: slip(solve(c)), slip(dq), fn.ravel(), h, ctp)
        if ctp.solver != "newton":
            return solve(coef)

        def solve_linear(hess: np.ndarray, f0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            hs = h * np.stack([hess[:, 0, 0], hess[:, 0, 1], hess[:, 1, 1]], axis=1).reshape(*fn.shape, 3)
            ct, ctq = terms(rxy, hs, (h * f0).reshape(rxy.shape[:2]), qd)
            blk, rr = list(blocks), list(rhs)
            for gi, (srows, m) in self.contact.spans.items():
                blk[gi] = blk[gi] + ct[srows, :m, :m]
                rr[gi] = rr[gi] - ctq[srows, :m]
            dq = self._solve(blk, rr)
            u = v0 + np.matmul(rxy, self.contact.stack(dq)[:, :, None]).reshape(v0.shape)
            return u.reshape(-1, 2), np.concatenate([d.ravel() for d in dq])

        flat = newton_friction(solve_linear, coef, fn.ravel(), ctp)[0]
        out, start = [], 0
        for d in dq:
            out.append(flat[start : start + d.size].reshape(d.shape))
            start += d.size
        return out
