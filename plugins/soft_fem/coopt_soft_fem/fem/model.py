"""Full-order model: corotational FEM, lumped mass, implicit Euler with Rayleigh damping.

One linearised backward-Euler step per time step (as SOFA's EulerImplicit solver)::

    (M + h D + h^2 K) dv = h f(x, v) - h^2 K v,   v += dv,   x += h v

with ``D = a M + b K_el + C_contact`` and ``K`` the tangent of elastic, pressure, contact and
attachment forces. The sparse system is solved by SuperLU. A step whose result is implausible (a
node faster than ``max_speed``, a velocity jump over ``max_accel * h`` or an inverted element) is
retried as two half steps, recursively up to ``max_halvings`` times, before the model is flagged
unstable: near a buckling configuration of the pressurised legs the pressure tangent can make
``M + h D + h^2 K`` nearly singular, and one linearised step then throws nodes tens of millimetres
(a 4x smaller ``h^2 K`` is far from singular).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from coopt_core.batch import restore_array, snapshot_part
from coopt_soft_fem.fem.contact import (
    NormalContact,
    friction_coefficient,
    friction_schedule,
    newton_friction,
    normal_contact,
)
from coopt_soft_fem.fem.elements import elastic_forces, element_data, tangent_blocks
from coopt_soft_fem.fem.pressure import pressure_forces, pressure_jacobian_blocks
from coopt_soft_fem.fem.scene import Scene
from coopt_soft_fem.threads import one_blas_thread

SOLVER_ERRORS = (np.linalg.LinAlgError, RuntimeError, FloatingPointError)  # a failed step, not a bug


def factorize(matrix):
    """Sparse LU of a (structurally and numerically) symmetric step matrix.

    SuperLU in symmetric mode: minimum-degree ordering on ``A + A^T`` with diagonal pivots preferred
    (threshold 0.1, so a small diagonal still pivots). On these matrices it has about half the fill of
    SuperLU's default (COLAMD, unsymmetric) and factors 1.7-2.3x faster (2,094 to 11,220 unknowns;
    bench/soft_fem/diagnose.py cost), and the factorization is ~90% of a full-order step.
    """
    return splu(matrix, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1, options={"SymmetricMode": True})


def restored_array(state: dict[str, Any], key: str, shape: tuple[int, ...], what: str) -> np.ndarray:
    """A fresh copy of the array ``state[key]`` of a model's :meth:`~ModelBase.get_state`, checked to
    have ``shape`` (its own dtype kept).

    Raises:
        ConfigError: Naming ``what``, where the entry is missing, no array or of another shape.
    """
    value = snapshot_part(state, key, np.ndarray, what)
    out = np.empty(shape, dtype=value.dtype)
    restore_array(out, value, what)
    return out


class ModelBase:
    """What full and reduced models share: time, pressures, stability flag, accessors."""

    scene: Scene
    unstable: bool
    time: float
    reason: str

    def step(self, pressures: np.ndarray) -> bool:
        """Advance one time step with regulator pressures (kPa, in simulator units).

        Returns:
            False (and :attr:`unstable` set, state left at the last good step) if the step diverged.
        """
        if self.unstable:
            return False
        p = np.asarray(pressures, dtype=float).reshape(-1)
        if p.size != self.scene.n_regulators:
            raise ValueError(f"expected {self.scene.n_regulators} pressures, got {p.size}")
        try:
            with np.errstate(all="ignore"):
                ok, reason = self._step(p)
        except SOLVER_ERRORS as exc:
            ok, reason = False, f"solver failure: {exc}"
        if not ok:
            self.unstable, self.reason = True, reason
            return False
        self.time += self.scene.params.dt
        return True

    def get_state(self) -> dict[str, Any]:
        """Everything the next steps depend on (numbers, strings and copies of arrays).

        :meth:`set_state` on a model of the same scene continues from it bit for bit (batch
        snapshots of :class:`~coopt_soft_fem.env.CrawlerEnv` hold it).
        """
        return {"time": self.time, "unstable": self.unstable, "reason": self.reason, **self._get_state()}

    def set_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`get_state`, on a model of the same scene.

        Raises:
            ConfigError: Where ``state`` lacks an entry or holds arrays of other shapes (a state of
                another design or of the other model kind).
        """
        what = f"a {type(self).__name__}"
        time = float(snapshot_part(state, "time", (int, float), what))
        unstable = bool(snapshot_part(state, "unstable", bool, what))
        reason = snapshot_part(state, "reason", str, what)
        self._set_state(state, what)
        self.time, self.unstable, self.reason = time, unstable, reason

    def positions(self) -> np.ndarray:
        """World positions of every node, parts concatenated, ``(N, 3)``."""
        raise NotImplementedError

    def part_positions(self, i: int) -> np.ndarray:
        """World positions of part ``i``'s nodes."""
        x = self.positions()
        return x[self.offsets[i] : self.offsets[i + 1]]

    def centre(self, part: int = 0) -> np.ndarray:
        """Mean node position of a part (the disk's centre for a crawler)."""
        return self.part_positions(part).mean(axis=0)

    def _step(self, p: np.ndarray) -> tuple[bool, str]:
        raise NotImplementedError

    def _get_state(self) -> dict[str, Any]:
        """The model kind's part of :meth:`get_state`."""
        raise NotImplementedError

    def _set_state(self, state: dict[str, Any], what: str) -> None:
        """Take the model kind's part of :meth:`set_state` (``what`` names the model in errors)."""
        raise NotImplementedError


class FullModel(ModelBase):
    """Full-order simulation of a :class:`Scene`.

    Args:
        scene: Parts, attachments and parameters.
    """

    def __init__(self, scene: Scene) -> None:
        one_blas_thread()
        self.scene = scene
        prm = scene.params
        parts = scene.parts
        sizes = [p.mesh.num_nodes for p in parts]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        n = int(self.offsets[-1])
        self.n = n
        self.rest = np.vstack([p.rest_world() for p in parts])
        self.mass = np.concatenate([p.mesh.lumped_masses() for p in parts])
        tets, young, poisson = [], [], []
        faces, face_reg, contact, fixed = [], [], [], []
        for i, p in enumerate(parts):
            o = self.offsets[i]
            tets.append(p.mesh.tets + o)
            young.append(np.array([m.young for m in p.mesh.materials])[p.mesh.material])
            poisson.append(np.array([m.poisson for m in p.mesh.materials])[p.mesh.material])
            if p.regulator >= 0 and len(p.mesh.chamber_faces):
                faces.append(p.mesh.chamber_faces + o)
                face_reg.append(np.full(len(p.mesh.chamber_faces), p.regulator))
            contact.append(p.mesh.node_sets.get("contact", np.zeros(0, dtype=np.int64)) + o)
            fixed.append(np.asarray(p.fixed, dtype=np.int64) + o)
        self.tets = np.vstack(tets)
        self.elems = element_data(self.rest[self.tets], np.concatenate(young), np.concatenate(poisson))
        self._rest_sign = np.sign(self._signed_volumes(self.rest))
        self.faces = np.vstack(faces) if faces else np.zeros((0, 3), dtype=np.int64)
        self.face_reg = np.concatenate(face_reg) if face_reg else np.zeros(0, dtype=np.int64)
        self.contact_nodes = np.unique(np.concatenate(contact))
        self.fixed_nodes = np.unique(np.concatenate(fixed))
        rows, cols, vals = scene.tie_matrix(self.offsets)
        self.n_ties = len(scene.attachments)
        self.tie_j = sp.csr_matrix((vals, (rows, cols)), shape=(self.n_ties, n))
        self.tie_d0 = self.tie_j @ self.rest  # stretch at rest (zero for coincident nodes)
        self.gravity = self.mass[:, None] * np.asarray(prm.gravity)[None, :]
        self._build_pattern()
        self.reset()

    # -- sparse pattern ----------------------------------------------------------------------
    def _build_pattern(self) -> None:
        def block_entries(rn: np.ndarray, cn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            i = np.arange(3)
            r = (3 * rn)[:, None, None] + i[None, :, None]
            c = (3 * cn)[:, None, None] + i[None, None, :]
            return np.broadcast_to(r, (len(rn), 3, 3)).ravel(), np.broadcast_to(c, (len(rn), 3, 3)).ravel()

        t = self.tets
        rn = np.repeat(t, 4, axis=1).ravel()  # (ne*16) node rows a for block (a,b)
        cn = np.tile(t, (1, 4)).ravel()
        # element tangent (ne,12,12) reshaped to (ne,4,3,4,3) -> order (e,a,b,i,j) for block_entries
        self._el_r, self._el_c = block_entries(rn, cn)
        nf = len(self.faces)
        if nf:
            a, b, c = self.faces[:, 0], self.faces[:, 1], self.faces[:, 2]
            prn = np.concatenate([a, a, b, b, c, c])
            pcn = np.concatenate([b, c, c, a, a, b])
        else:
            prn = pcn = np.zeros(0, dtype=np.int64)
        self._pr_r, self._pr_c = block_entries(prn, pcn)
        jtj = (self.tie_j.T @ self.tie_j).tocoo()  # node-level J^T J; the tangent is k J^T J x I_3
        i3 = np.arange(3)
        self._att_r = (3 * jtj.row[:, None] + i3).ravel()
        self._att_c = (3 * jtj.col[:, None] + i3).ravel()
        self._att_v = np.repeat(jtj.data, 3) * self.scene.params.attach_stiffness
        nd = 3 * self.n
        diag = np.arange(nd)
        rows = np.concatenate([self._el_r, self._pr_r, self._att_r, diag])
        cols = np.concatenate([self._el_c, self._pr_c, self._att_c, diag])
        keys = cols.astype(np.int64) * nd + rows  # CSC order: column-major
        ukeys, inv = np.unique(keys, return_inverse=True)
        self._nnz = len(ukeys)
        self._indices = (ukeys % nd).astype(np.int32)
        colsu = ukeys // nd
        self._indptr = np.searchsorted(colsu, np.arange(nd + 1)).astype(np.int32)
        ne, npb, na = len(self._el_r), len(self._pr_r), len(self._att_r)
        self._pos_el = inv[:ne]
        self._pos_pr = inv[ne : ne + npb]
        self._pos_att = inv[ne + npb : ne + npb + na]
        self._pos_diag = inv[ne + npb + na :]
        fixed_dof = np.zeros(nd, dtype=bool)
        for k in range(3):
            fixed_dof[3 * self.fixed_nodes + k] = True
        self._fixed_dof = fixed_dof
        self._keep = ~(fixed_dof[self._indices] | np.repeat(fixed_dof, np.diff(self._indptr)))
        # positions of each contact node's (x, y) and (y, x) entries, for anisotropic friction tangents
        cn = self.contact_nodes
        self._pos_xy = self._position(3 * cn, 3 * cn + 1)
        self._pos_yx = self._position(3 * cn + 1, 3 * cn)

    def _position(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Positions in the step matrix's data of entries ``(rows, cols)`` (all in its pattern)."""
        starts = self._indptr[cols]
        pos = np.array([s + np.searchsorted(self._indices[s:e], r) for s, e, r in
                        zip(starts, self._indptr[cols + 1], rows)], dtype=np.int64)
        if pos.size and not np.array_equal(self._indices[pos], rows):
            raise AssertionError("friction tangent entries outside the step matrix's pattern")
        return pos

    def _matrix(self, data: np.ndarray) -> sp.csc_matrix:
        nd = 3 * self.n
        return sp.csc_matrix((data, self._indices, self._indptr), shape=(nd, nd))

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to rest, at time 0."""
        self.x = self.rest.copy()
        self.v = np.zeros_like(self.x)
        self.time = 0.0
        self.unstable = False
        self.reason = ""

    def positions(self) -> np.ndarray:
        return self.x

    def _get_state(self) -> dict[str, Any]:
        return {"x": self.x.copy(), "v": self.v.copy()}

    def _set_state(self, state: dict[str, Any], what: str) -> None:
        x = restored_array(state, "x", self.rest.shape, what)
        self.x, self.v = x, restored_array(state, "v", self.rest.shape, what)

    def forces(self, x: np.ndarray, v: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Total force on every node ``(N, 3)`` (elastic, gravity, pressure, contact, ties; no damping)."""
        return self._forces(x, v, p, tangent=False, with_friction=True)[0]

    def _forces(self, x: np.ndarray, v: np.ndarray, p: np.ndarray, tangent: bool, with_friction: bool = False):
        prm = self.scene.params
        fe, rot = elastic_forces(x[self.tets], self.elems)
        f = np.zeros_like(x)
        np.add.at(f, self.tets.ravel(), fe.reshape(-1, 3))
        f += self.gravity
        p_face = p[self.face_reg] if len(self.faces) else np.zeros(0)
        if len(self.faces):
            f += pressure_forces(x, self.faces, p_face)
        cn = self.contact_nodes
        cs = normal_contact(x[cn], v[cn], prm.contact)
        f[cn, 2] += cs.force_z
        if with_friction:
            f[cn, :2] -= friction_coefficient(v[cn, :2], cs.fn, prm.contact)[:, None] * v[cn, :2]
        if self.n_ties:
            f -= prm.attach_stiffness * (self.tie_j.T @ (self.tie_j @ x - self.tie_d0))
        if not tangent:
            return f, None
        return f, (rot, p_face, cs)

    def _tangent(self, x: np.ndarray, rot: np.ndarray, p_face: np.ndarray, cs) -> tuple[np.ndarray, np.ndarray]:
        """CSC data of the elastic tangent and of the other (pressure, tie, contact) tangents."""
        kt = tangent_blocks(rot, self.elems).reshape(-1, 4, 3, 4, 3).transpose(0, 1, 3, 2, 4).ravel()
        kel = np.bincount(self._pos_el, weights=kt, minlength=self._nnz)
        kother = np.zeros(self._nnz)
        if len(self.faces):
            _, _, blocks = pressure_jacobian_blocks(x, self.faces, p_face)
            kother += np.bincount(self._pos_pr, weights=-blocks.ravel(), minlength=self._nnz)
        if self.n_ties:
            kother += np.bincount(self._pos_att, weights=self._att_v, minlength=self._nnz)
        kdiag = np.zeros((self.n, 3))
        kdiag[self.contact_nodes, 2] = cs.kz
        kother[self._pos_diag] += kdiag.ravel()
        return kel, kother

    def solve_static(self, pressures: np.ndarray, iterations: int = 30, tol: float = 1e-8) -> float:
        """Newton iterations toward static equilibrium from the current state (velocities zeroed).

        Needs clamped nodes (or contact) to remove rigid motions. Returns the final force residual
        relative to the applied load.
        """
        p = np.asarray(pressures, dtype=float).reshape(-1)
        self.v[:] = 0.0
        ref = None
        for _ in range(iterations):
            f, (rot, p_face, cs) = self._forces(self.x, self.v, p, tangent=True)
            f[self.fixed_nodes] = 0.0
            res = float(np.linalg.norm(f))
            ref = res if ref is None else ref
            if res <= tol * max(ref, 1e-30):
                break
            kel, kother = self._tangent(self.x, rot, p_face, cs)
            data = kel + kother
            rhs = f.ravel().copy()
            if self.fixed_nodes.size:
                data = data * self._keep
                data[self._pos_diag[self._fixed_dof]] = 1.0
                rhs[self._fixed_dof] = 0.0
            self.x = self.x + factorize(self._matrix(data)).solve(rhs).reshape(-1, 3)
        return res / max(ref, 1e-30)

    def _step(self, p: np.ndarray) -> tuple[bool, str]:
        prm = self.scene.params
        ok, reason = self._advance(p, prm.dt, prm.max_halvings)
        if not ok and prm.max_halvings:
            reason += f" (retried in steps down to {prm.dt / 2 ** prm.max_halvings:g} s)"
        return ok, reason

    def _advance(self, p: np.ndarray, h: float, halvings: int) -> tuple[bool, str]:
        """One step of length ``h``, or two of ``h / 2`` (recursively, ``halvings`` deep) if it diverges."""
        try:
            ok, reason = self._trial(p, h)
        except SOLVER_ERRORS as exc:  # e.g. a singular matrix: halving may still get through
            ok, reason = False, f"solver failure: {exc}"
        if ok or halvings == 0:
            return ok, reason
        x, v = self.x, self.v
        for _ in range(2):
            ok, reason = self._advance(p, h / 2, halvings - 1)
            if not ok:
                self.x, self.v = x, v  # back to the last good full step
                return False, reason
        return True, ""

    def _signed_volumes(self, x: np.ndarray) -> np.ndarray:
        """Six times the signed volume of every element at positions ``x``."""
        e = x[self.tets]
        return np.einsum("ei,ei->e", np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0]), e[:, 3] - e[:, 0])

    def _inverted(self, x: np.ndarray) -> int:
        """Number of elements turned inside out (or flat) at positions ``x``."""
        return int(np.count_nonzero(self._signed_volumes(x) * self._rest_sign <= 0))

    def _linear_system(self, p: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, NormalContact]:
        """The linearised backward-Euler step of length ``h`` without friction: CSC data of its matrix
        (:meth:`_matrix`), its right-hand side (the velocity change solves it) and the normal contact."""
        prm = self.scene.params
        a, b = prm.rayleigh_mass, prm.rayleigh_stiffness
        x, v = self.x, self.v
        f, (rot, p_face, cs) = self._forces(x, v, p, tangent=True)
        kel, kother = self._tangent(x, rot, p_face, cs)
        cdiag = np.zeros((self.n, 3))
        cdiag[self.contact_nodes, 2] = cs.cz
        mdiag = np.repeat(self.mass, 3)
        kel_m, koth_m = self._matrix(kel), self._matrix(kother)
        vf = v.ravel()
        kel_v = kel_m @ vf
        rhs0 = h * (f.ravel() - a * mdiag * vf - b * kel_v) - h * h * (kel_v + koth_m @ vf)
        data0 = h * (h + b) * kel + h * h * kother
        data0[self._pos_diag] += (1 + h * a) * mdiag + h * cdiag.ravel()
        if self.fixed_nodes.size:
            data0 = data0 * self._keep
            data0[self._pos_diag[self._fixed_dof]] = 1.0
            rhs0[self._fixed_dof] = 0.0
        return data0, rhs0, cs

    def _solve_linear_friction(self, data0: np.ndarray, rhs0: np.ndarray, active: np.ndarray, hess: np.ndarray,
                               f0: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """The step with the touching nodes' friction resistance linearised as ``f0 + H u`` in their
        end-of-step slips ``u`` (:func:`~coopt_soft_fem.fem.contact.newton_friction`).

        Returns:
            ``(u (k, 2), dv (3 n,))``.
        """
        act = self.contact_nodes[active]
        ix, iy = 3 * act, 3 * act + 1
        v0 = self.v[act, :2]
        data, rhs = data0.copy(), rhs0.copy()
        data[self._pos_diag[ix]] += h * hess[:, 0, 0]
        data[self._pos_diag[iy]] += h * hess[:, 1, 1]
        data[self._pos_xy[active]] += h * hess[:, 0, 1]
        data[self._pos_yx[active]] += h * hess[:, 1, 0]
        g = f0 + np.einsum("kij,kj->ki", hess, v0)
        rhs[ix] -= h * g[:, 0]
        rhs[iy] -= h * g[:, 1]
        if self.fixed_nodes.size:
            rhs[self._fixed_dof] = 0.0
        dv = factorize(self._matrix(data)).solve(rhs)
        return v0 + dv.reshape(-1, 3)[act, :2], dv

    def _trial(self, p: np.ndarray, h: float) -> tuple[bool, str]:
        """A linearised backward-Euler step of length ``h``, committed only if it is plausible."""
        prm = self.scene.params
        x, v = self.x, self.v
        nd = 3 * self.n
        cn = self.contact_nodes
        vf = v.ravel()
        fixed = self.fixed_nodes.size > 0
        data0, rhs0, cs = self._linear_system(p, h)
        solve = lambda d, r: factorize(self._matrix(d)).solve(r).reshape(-1, 3)  # noqa: E731
        dv = solve(data0, rhs0)
        if np.any(cs.active):
            ctp = prm.contact
            act = cn[cs.active]
            fn = cs.fn[cs.active]
            idx = np.concatenate([3 * act, 3 * act + 1])

            def solve_with(coef: np.ndarray) -> np.ndarray:
                data, rhs = data0.copy(), rhs0.copy()
                c2 = np.concatenate([coef, coef])
                data[self._pos_diag[idx]] += h * c2
                rhs[idx] -= h * c2 * vf[idx]
                if fixed:
                    rhs[self._fixed_dof] = 0.0
                self._dv = solve(data, rhs)
                return np.linalg.norm(v[act, :2] + self._dv[act, :2], axis=1)

            free = np.linalg.norm(v[act, :2] + dv[act, :2], axis=1)
            coef = friction_schedule(solve_with, free, fn, h, ctp)
            if ctp.solver == "newton":
                dv = newton_friction(lambda hess, f0: self._solve_linear_friction(data0, rhs0, cs.active, hess, f0, h),
                                     coef, fn, ctp)[0].reshape(-1, 3)
            else:
                solve_with(coef)
                dv = self._dv
        v_new = v + dv
        x_new = x + h * v_new
        if not (np.all(np.isfinite(x_new)) and np.all(np.isfinite(v_new))):
            return False, "non-finite state"
        speed = float(np.max(np.abs(v_new))) if nd else 0.0
        if speed > prm.max_speed:
            return False, f"node speed {speed:.3g} mm/s exceeds max_speed {prm.max_speed:g}"
        jump = float(np.max(np.abs(dv))) if nd else 0.0
        if jump > prm.max_accel * h:
            return False, (f"a node's velocity jumped by {jump:.3g} mm/s in {h:g} s (max_accel "
                           f"{prm.max_accel:g} mm/s^2)")
        inverted = self._inverted(x_new)
        if inverted:
            return False, f"{inverted} element(s) inverted"
        self.x, self.v = x_new, v_new
        return True, ""
