"""Reduced-order model: every part moves in its (rotated) POD basis, forces from ECSW elements.

World positions of part ``p`` are ``x = R_p (X + Phi q_p) + t_p``: its part basis rotated into
place (the thesis's modular reduction). Elastic and pressure forces are objective, so they are
evaluated in the part's own frame, batched over all parts that share a reduction (e.g. every leg);
gravity, floor contact and ties use the rotated bases. The same linearised implicit Euler step as
:class:`~coopt_soft_fem.fem.model.FullModel` is Galerkin-projected. Its matrix is arrow-shaped
when every tie joins part 0 (the disk) to another part, and is then solved by eliminating the leg
blocks (batched) onto the disk block. Tangents of elastic and pressure forces are refreshed every
``params.tangent_every`` steps.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from coopt_core.errors import ConfigError
from coopt_soft_fem.fem.contact import friction_schedule, normal_contact
from coopt_soft_fem.fem.elements import ElementData, elastic_forces, element_data
from coopt_soft_fem.fem.model import ModelBase
from coopt_soft_fem.fem.pressure import pressure_jacobian_blocks
from coopt_soft_fem.fem.scene import Scene
from coopt_soft_fem.threads import one_blas_thread

_PRESSURE_TERMS: dict[int, tuple] = {}


def _pressure_tangent_terms(red, faces: np.ndarray, phi_c: np.ndarray, rest_c: np.ndarray):
    """``(K0, K1)`` with ``-Phi^T H(X + Phi q) Phi = K0 + (q @ K1).reshape(m, m)`` at unit pressure.

    ``H`` (the chamber volume's Hessian) is linear in the positions, so this is exact; computed once
    per reduction and cached.
    """
    key = id(red)
    hit = _PRESSURE_TERMS.get(key)
    if hit is not None and hit[0] is red:
        return hit[1], hit[2]
    m = phi_c.shape[2]

    def term(y: np.ndarray) -> np.ndarray:
        if not len(faces):
            return np.zeros((m, m))
        rows, cols, blocks = pressure_jacobian_blocks(y, faces, np.ones(len(faces)))
        jphi = np.zeros_like(phi_c)
        np.add.at(jphi, rows, np.einsum("kij,kjm->kim", blocks, phi_c[cols]))
        return -np.einsum("nim,nik->mk", phi_c, jphi)

    k0 = term(rest_c)
    k1 = np.stack([term(phi_c[:, :, j]) for j in range(m)]).reshape(m, m * m)
    _PRESSURE_TERMS[key] = (red, k0, k1)
    return k0, k1


class _Group:
    """Parts sharing one mesh and reduction, simulated together."""

    def __init__(self, parts: list, idx: np.ndarray, gravity: np.ndarray) -> None:
        first = parts[0]
        red, mesh = first.reduction, first.mesh
        self.parts = parts
        self.idx = idx  # (G, m) positions in the global coordinate vector
        self.G, self.m = idx.shape
        phi = np.asarray(red.basis, dtype=float)
        self.phi = phi
        self.rest = mesh.nodes
        self.rot = np.stack([np.asarray(p.rotation, dtype=float) for p in parts])
        self.trans = np.stack([np.asarray(p.translation, dtype=float) for p in parts])
        mass = mesh.lumped_masses()
        self.mass_r = np.einsum("n,nim,nik->mk", mass, phi, phi, optimize=True)
        g_local = np.einsum("gji,j->gi", self.rot, gravity)  # R^T g per part
        self.grav_r = np.einsum("nim,n,gi->gm", phi, mass, g_local, optimize=True)
        el = np.asarray(red.elements)
        tets = mesh.tets[el]
        young = np.array([m.young for m in mesh.materials])[mesh.material[el]]
        nu = np.array([m.poisson for m in mesh.materials])[mesh.material[el]]
        base = element_data(mesh.nodes[tets], young, nu)
        self.ns = len(el)
        tile = lambda a: np.concatenate([a] * self.G)  # noqa: E731
        self.elems = ElementData(tile(base.rest), tile(base.stiffness), tile(base.rest_frame), tile(base.volume),
                                 tile(base.sqrt_stiffness))
        self.sqrt_k = base.sqrt_stiffness
        self.w = np.asarray(red.weights, dtype=float)
        self.sqrt_w = np.sqrt(self.w)
        self.phi_e = phi[tets]  # (ns, 4, 3, m)
        self.phi_e2 = np.ascontiguousarray(self.phi_e.reshape(-1, self.m))
        # sqrt(K) as (ns, 3, 4*6): node-block rows gathered so one 3x3 rotation acts on all 4 blocks
        self.sqrt_k3 = np.ascontiguousarray(
            base.sqrt_stiffness.reshape(-1, 4, 3, 6).transpose(0, 2, 1, 3).reshape(-1, 3, 24))
        self.rest_e = mesh.nodes[tets]
        self.regulator = np.array([p.regulator for p in parts])
        faces = mesh.chamber_faces if np.any(self.regulator >= 0) else np.zeros((0, 3), dtype=np.int64)
        cn = np.unique(faces)
        remap = -np.ones(mesh.num_nodes, dtype=np.int64)
        remap[cn] = np.arange(cn.size)
        self.faces = remap[faces]
        self.phi_c, self.rest_c = phi[cn], mesh.nodes[cn]
        self.phi_c2 = np.ascontiguousarray(self.phi_c.reshape(-1, self.m))
        nf = len(self.faces)
        self.inc = np.zeros((3, cn.size, nf))  # corner incidence: node forces = inc[k] @ face terms
        for k in range(3):
            self.inc[k, self.faces[:, k], np.arange(nf)] = 1.0
        sn = mesh.node_sets.get("contact", np.zeros(0, dtype=np.int64))
        self.phi_s = np.einsum("gij,njm->gnim", self.rot, phi[sn])  # world-rotated contact rows
        self.phi_s2 = np.ascontiguousarray(self.phi_s.reshape(self.G, -1, self.m))
        self.rest_s = np.einsum("gij,nj->gni", self.rot, mesh.nodes[sn]) + self.trans[:, None, :]
        self.mean_phi = phi.mean(axis=0)
        self.mean_rest = mesh.nodes.mean(axis=0)
        self.kel = None
        self.kpu = None
        self.kp0, self.kp1 = _pressure_tangent_terms(red, self.faces, self.phi_c, self.rest_c)

    def world_rows(self, g: int, node: int) -> tuple[np.ndarray, np.ndarray]:
        """``(rest position, basis rows (3, m))`` of a node of part ``g`` in the world frame."""
        return self.rot[g] @ self.rest[node] + self.trans[g], self.rot[g] @ self.phi[node]

    def positions(self, g: int, q: np.ndarray) -> np.ndarray:
        """World node positions of part ``g`` at reduced coordinates ``q``."""
        local = self.rest + self.phi @ q
        return local @ self.rot[g].T + self.trans[g]

    def internal(self, q: np.ndarray, p_part: np.ndarray, refresh: bool):
        """Elastic + pressure generalized forces ``(G, m)`` and tangents (refreshed if asked)."""
        G, ns, m = self.G, self.ns, self.m
        xe = self.rest_e[None] + (self.phi_e2 @ q.T).T.reshape(G, ns, 4, 3)
        fe, rot = elastic_forces(xe.reshape(G * ns, 4, 3), self.elems)
        fe = fe.reshape(G, ns, 4, 3) * self.w[None, :, None, None]
        f = fe.reshape(G, -1) @ self.phi_e2
        if refresh or self.kel is None:
            # K_t = R K R^T = (R S)(R S)^T per element, so Phi^T K_t Phi = Q^T Q with Q = (R S)^T Phi
            rs = np.matmul(rot.reshape(G, ns, 3, 3), self.sqrt_k3[None])  # (G, ns, 3, 24)
            rs = rs.reshape(G, ns, 3, 4, 6).transpose(0, 1, 3, 2, 4).reshape(G, ns, 12, 6)
            rs = rs * self.sqrt_w[None, :, None, None]
            qm = np.matmul(rs.transpose(0, 1, 3, 2), self.phi_e2.reshape(1, ns, 12, m)).reshape(G, ns * 6, m)
            self.kel = np.matmul(qm.transpose(0, 2, 1), qm)
        kp = None
        if len(self.faces):
            xc = self.rest_c[None] + (self.phi_c2 @ q.T).T.reshape(G, -1, 3)
            a, b, c = (xc[:, self.faces[:, k]] for k in range(3))
            terms = (np.cross(b, c), np.cross(c, a), np.cross(a, b))
            fc = sum(np.matmul(self.inc[k], terms[k]) for k in range(3)) / 6.0
            f += (fc.reshape(G, -1) @ self.phi_c2) * p_part[:, None]
            if refresh or self.kpu is None:
                # the volume Hessian is linear in x, hence exactly affine in q
                self.kpu = self.kp0[None] + (q @ self.kp1).reshape(G, m, m)
            kp = self.kpu * p_part[:, None, None]
        return f, self.kel, kp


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
        self.where: list[tuple[int, int]] = [(0, 0)] * len(scene.parts)
        for members in keys.values():
            idx = np.stack([np.arange(self.part_slices[i].start, self.part_slices[i].stop) for i in members])
            gi = len(self.groups)
            self.groups.append(_Group([scene.parts[i] for i in members], idx, grav))
            for g, i in enumerate(members):
                self.where[i] = (gi, g)
        self.offsets = np.concatenate([[0], np.cumsum([p.mesh.num_nodes for p in scene.parts])]).astype(np.int64)
        self.mass_r = np.zeros((off, off))
        self.grav_r = np.zeros(off)
        for grp in self.groups:
            self.mass_r[grp.idx[:, :, None], grp.idx[:, None, :]] = grp.mass_r[None]
            self.grav_r[grp.idx] = grp.grav_r
        j = np.zeros((3 * len(scene.attachments), off))
        d0 = np.zeros(3 * len(scene.attachments))
        for r, (pa, na, pb, nb) in enumerate(scene.attachments):
            (ga, ia), (gb, ib) = self.where[pa], self.where[pb]
            xa, ja = self.groups[ga].world_rows(ia, na)
            xb, jb = self.groups[gb].world_rows(ib, nb)
            j[3 * r : 3 * r + 3, self.part_slices[pa]] += ja
            j[3 * r : 3 * r + 3, self.part_slices[pb]] -= jb
            d0[3 * r : 3 * r + 3] = xa - xb
        k = prm.attach_stiffness
        self.k_att = k * j.T @ j
        self.f_att0 = -k * j.T @ d0
        self._setup_arrow()
        self.reset()

    def _setup_arrow(self) -> None:
        """Use block elimination when all ties join part 0 to one other part and the others have equal size."""
        att = self.scene.attachments
        others = list(range(1, len(self.scene.parts)))
        sizes = {self.part_slices[i].stop - self.part_slices[i].start for i in others}
        self.arrow = bool(others) and len(sizes) == 1 and all((a == 0) != (b == 0) for a, _, b, _ in att)
        if self.arrow:
            self.li = np.stack([np.arange(self.part_slices[i].start, self.part_slices[i].stop) for i in others])
            self.di = np.arange(self.part_slices[0].start, self.part_slices[0].stop)

    def _solve(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if not self.arrow:
            return sla.solve(a, b, assume_a="sym", check_finite=False)
        li, di = self.li, self.di
        all_ = a[li[:, :, None], li[:, None, :]]
        ald = a[li[:, :, None], di[None, None, :]]
        adl = a[di[None, :, None], li[:, None, :]]
        rhs = np.concatenate([ald, b[li][:, :, None]], axis=2)
        y = np.linalg.solve(all_, rhs)
        s = a[np.ix_(di, di)] - np.einsum("pdm,pmk->dk", adl, y[:, :, :-1])
        r = b[di] - np.einsum("pdm,pm->d", adl, y[:, :, -1])
        xd = np.linalg.solve(s, r)
        out = np.empty_like(b)
        out[di] = xd
        out[li] = y[:, :, -1] - y[:, :, :-1] @ xd
        return out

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
        h, a, b = prm.dt, prm.rayleigh_mass, prm.rayleigh_stiffness
        refresh = self._steps % max(1, prm.tangent_every) == 0
        n = self.size
        ctp = prm.contact
        f = self.grav_r + self.f_att0 - self.k_att @ self.q
        kel = np.zeros((n, n))
        kother = self.k_att.copy()
        cz = np.zeros((n, n))
        fric = []  # (group, active g, active rows (na, 2, m), fn, v0)
        for grp in self.groups:
            q, qd = self.q[grp.idx], self.qd[grp.idx]
            p_part = np.where(grp.regulator >= 0, p[np.maximum(grp.regulator, 0)], 0.0)
            fi, kg, kp = grp.internal(q, p_part, refresh)
            f[grp.idx] += fi
            blk = (grp.idx[:, :, None], grp.idx[:, None, :])
            kel[blk] = kg
            if kp is not None:
                kother[blk] += kp
            if grp.phi_s.shape[1]:
                xs = grp.rest_s + np.matmul(grp.phi_s2, q[:, :, None]).reshape(grp.rest_s.shape)
                act = xs[:, :, 2] < ctp.floor_z
                for g in np.nonzero(act.any(axis=1))[0]:
                    an = np.nonzero(act[g])[0]
                    rows = grp.phi_s[g, an]  # (na, 3, m)
                    vs = rows @ qd[g]  # (na, 3)
                    nc = normal_contact(xs[g, an], vs, ctp)
                    pz = rows[:, 2, :]
                    sl = grp.idx[g]
                    f[sl] += nc.force_z @ pz
                    kother[np.ix_(sl, sl)] += pz.T @ (nc.kz[:, None] * pz)
                    cz[np.ix_(sl, sl)] += pz.T @ (nc.cz[:, None] * pz)
                    fric.append((sl, rows[:, :2, :].reshape(-1, grp.m), nc.fn, vs[:, :2]))
        self._steps += 1
        k_all = kel + kother
        damp = a * self.mass_r + b * kel + cz
        rhs0 = h * (f - damp @ self.qd) - h * h * (k_all @ self.qd)
        a0 = self.mass_r + h * damp + h * h * k_all
        dq = self._solve(a0, rhs0)
        if fric:
            fn = np.concatenate([x[2] for x in fric])
            v0 = np.concatenate([x[3] for x in fric])

            def tangential(dq: np.ndarray) -> np.ndarray:
                return np.concatenate([(rows @ dq[sl]).reshape(-1, 2) for sl, rows, _, _ in fric])

            def solve_with(coef: np.ndarray) -> np.ndarray:
                amat, rhs = a0.copy(), rhs0.copy()
                start = 0
                for sl, rows, _, _ in fric:
                    na = len(rows) // 2
                    c = np.repeat(coef[start : start + na], 2)
                    start += na
                    ct = rows.T @ (c[:, None] * rows)
                    amat[np.ix_(sl, sl)] += h * ct
                    rhs[sl] -= h * ct @ self.qd[sl]
                self._dq = self._solve(amat, rhs)
                return np.linalg.norm(v0 + tangential(self._dq), axis=1)

            free = np.linalg.norm(v0 + tangential(dq), axis=1)
            coef = friction_schedule(solve_with, free, fn, h, ctp)
            solve_with(coef)
            dq = self._dq
        qd_new = self.qd + dq
        q_new = self.q + h * qd_new
        if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(qd_new))):
            return False, "non-finite state"
        speed = max((float(np.max(np.abs(np.matmul(grp.phi_s2, qd_new[grp.idx][:, :, None]))))
                     for grp in self.groups if grp.phi_s.shape[1]), default=0.0)
        if speed > prm.max_speed:
            return False, f"node speed {speed:.3g} mm/s exceeds max_speed {prm.max_speed:g}"
        self.q, self.qd = q_new, qd_new
        return True, ""
