"""Static-correction modes: does enriching a reduction's bases with the step operator's responses to unit
loads where the parts are loaded at single nodes (the ties, the sole's ends) move the Galerkin model's
error? (docs/soft_fem_results.md, session 17.)

Usage:
    python bench/soft_fem/static_modes.py --mesh refined [--seconds 8] [--variants shipped,ties,...]
    python bench/soft_fem/static_modes.py --mesh default [--variants ...]
    python bench/soft_fem/static_modes.py --stage residual

``residual`` (refined): what of the two-leg full run's legs the shipped leg basis misses, in the
Euclidean norm and in elastic energy (``K`` at rest), and which elements hold that energy.

Every variant but ``ecsw`` is the all-element Galerkin model (no hyperreduction) on the shipped bases
plus: ``ties``, the leg's 12 responses to unit loads at its 4 tie nodes; ``ties_disk``, also the disk's
at its tie nodes (of the animation's design on the refined mesh, of all 8 slots on the default one);
``ends<r>`` (refined), the leg's first ``r`` responses, as a POD in the operator's norm, to unit loads at
its sole nodes within 3 mm of either end. ``ecsw`` is the shipped reduction itself, ``shipped`` its bases
with every element. The step operator is the full model's without contact and pressure,
``(1 + h a) M + (h b + h^2) K + h^2 k_tie`` at rest. Refined (the shipped 162-mode reduction): compared
with the cached two-leg 20-s full run (``refined_mesh.py --stage full --p-top 240 --seconds 20 --only
two_legs_90deg``) over its first ``--seconds``; default: the four 6-s animations
(``bench_reduction.run_full``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_reduction as br  # noqa: E402
import refined_mesh as rm  # noqa: E402
from coopt_soft_fem.fem.mesh import DEFAULT_LEG, TetMesh  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel  # noqa: E402
from coopt_soft_fem.fem.robot import crawler_meshes, crawler_scene  # noqa: E402
from coopt_soft_fem.fem.scene import Scene, SimParams  # noqa: E402
from coopt_soft_fem.reduction.ecsw import mesh_elements  # noqa: E402
from coopt_soft_fem.reduction.pod import orthonormal_basis  # noqa: E402
from coopt_soft_fem.reduction.snapshots import animate  # noqa: E402

TWO_LEGS = "two_legs_90deg"


def step_operator(mesh: TetMesh, tie_nodes: list[int], prm: SimParams) -> sp.csc_matrix:
    """The full model's step matrix of one part at rest, without contact and pressure (sparse, 3n x 3n)."""
    data, h, n = mesh_elements(mesh), prm.dt, 3 * mesh.num_nodes
    dof = (3 * mesh.tets[:, :, None] + np.arange(3)).reshape(-1, 12)
    k = sp.csr_matrix((data.stiffness.ravel(), (np.repeat(dof, 12, axis=1).ravel(), np.tile(dof, (1, 12)).ravel())),
                      shape=(n, n))
    mass = sp.diags(np.repeat(mesh.lumped_masses(), 3))
    tie = np.zeros(n)
    tie[(3 * np.asarray(tie_nodes)[:, None] + np.arange(3)).ravel()] = prm.attach_stiffness
    return ((1 + h * prm.rayleigh_mass) * mass + (h * prm.rayleigh_stiffness + h * h) * k
            + h * h * sp.diags(tie)).tocsc()


def unit_load_responses(a: sp.csc_matrix, nodes: np.ndarray) -> np.ndarray:
    """``A^-1`` of unit loads in x, y and z at each of ``nodes``, ``(n, 3, 3 len(nodes))``."""
    cols = (3 * np.asarray(nodes)[:, None] + np.arange(3)).ravel()
    loads = np.zeros((a.shape[0], len(cols)))
    loads[cols, np.arange(len(cols))] = 1.0
    return spla.splu(a).solve(loads).reshape(-1, 3, len(cols))


def operator_pod(a: sp.csc_matrix, x: np.ndarray, basis: np.ndarray, r: int) -> np.ndarray:
    """The first ``r`` POD modes, in the norm of ``a``, of ``x`` less its projection onto ``basis``."""
    flat, v = x.reshape(x.shape[0] * 3, -1), basis.reshape(basis.shape[0] * 3, -1)
    flat = flat - v @ (v.T @ flat)
    lam, psi = np.linalg.eigh(flat.T @ (a @ flat))
    top = np.argsort(lam)[::-1][:r]
    return ((flat @ psi[:, top]) / np.sqrt(lam[top])).reshape(x.shape[0], 3, r)


def tie_nodes(scene: Scene, part: int) -> list[int]:
    """The nodes of ``part`` that ties hold."""
    ties = scene.ties()
    held = {t.node_a for t in ties if t.part_a == part}
    return sorted(held | {n for t in ties if t.part_b == part for n in t.nodes_b})


def variants(geom, scene: Scene, reds, names: list[str]) -> dict:
    """``name -> (leg reduction, disk reduction)`` for the named variants (module docstring)."""
    bad = [n for n in names if n not in ("ecsw", "shipped", "ties", "ties_disk")
           and not (n.startswith("ends") and n[4:].isdigit())]
    if bad:
        raise SystemExit(f"unknown variant(s) {', '.join(map(repr, bad))}: ecsw, shipped, ties, ties_disk or ends<r>")
    prm = SimParams()
    leg, disk = crawler_meshes(geom)
    a_leg = step_operator(leg, tie_nodes(scene, 1), prm)
    out = {}
    for name in names:
        if name == "ecsw":
            out[name] = reds
            continue
        leg_basis, disk_basis = reds[0].basis, reds[1].basis
        if name.startswith("ties"):
            leg_basis = orthonormal_basis([leg_basis, unit_load_responses(a_leg, np.array(tie_nodes(scene, 1)))])
        if name == "ties_disk":
            a_disk = step_operator(disk, tie_nodes(scene, 0), prm)
            disk_basis = orthonormal_basis([disk_basis, unit_load_responses(a_disk, np.array(tie_nodes(scene, 0)))])
        if name.startswith("ends"):
            sole = leg.node_sets["contact"]
            x = leg.nodes[sole, 0]
            ends = sole[(x < x.min() + 3.0) | (x > x.max() - 3.0)]
            leg_basis = orthonormal_basis([leg_basis, operator_pod(a_leg, unit_load_responses(a_leg, ends), leg_basis,
                                                                   int(name[4:]))])
        out[name] = (rm._all_elements(leg_basis, reds[0], leg), rm._all_elements(disk_basis, reds[1], disk))
    return out


def refined(seconds: float, names: list[str]) -> None:
    ref = rm._load_full(TWO_LEGS, 20, 240.0)
    if ref is None:
        raise SystemExit("no cached two-leg 20-s full run")
    design, nreg, targets = br.animations(20, 240.0)[TWO_LEGS]
    reds = rm._reductions(240.0, 1e-4, 1e-3, None)
    for name, (lr, dr) in variants(rm.REFINED, crawler_scene(design, rm.REFINED, SimParams()), reds, names).items():
        c0 = time.process_time()
        run = animate(design, nreg, targets, seconds, rm.REFINED, SimParams(), rate=240.0 / 343.5 * br.RATE, every=5,
                      model_cls=ReducedModel, leg_reduction=lr, disk_reduction=dr)
        k = len(run["positions"])
        print(f"{name}: {lr.num_modes} leg / {dr.num_modes} disk modes, {time.process_time() - c0:.0f} s CPU; "
              f"disk x, full minus reduced, at {seconds:g} s: {ref['centre'][k - 1, 0] - run['centre'][-1, 0]:+.3f} mm",
              flush=True)
        rm.compare_over_time(TWO_LEGS, {key: ref[key][:k] for key in ("positions", "centre")}, run, seconds)


def default(names: list[str]) -> None:
    full, reds = br.run_full(6.0), br.cached_reductions(DEFAULT_LEG, 0.0032, 0.001, 343.5)
    every_slot = crawler_scene((1,) * 8, DEFAULT_LEG, SimParams())
    for name, (lr, dr) in variants(DEFAULT_LEG, every_slot, reds, names).items():
        c0, errs = time.process_time(), []
        for anim, (design, nreg, targets) in br.animations(6.0).items():
            run = animate(design, nreg, targets, 6.0, DEFAULT_LEG, SimParams(), rate=br.RATE, every=5,
                          model_cls=ReducedModel, leg_reduction=lr, disk_reduction=dr)
            errs.append(br.metrics(full[anim], run)["rel_rms"])
        print(f"{name} ({lr.num_modes} leg / {dr.num_modes} disk modes): "
              + " / ".join(f"{e * 100:.2f}" for e in errs) + f"%, mean {np.mean(errs) * 100:.2f}% "
              f"({time.process_time() - c0:.0f} s CPU)", flush=True)


def residual(first_frames: int = 20) -> None:
    """The two-leg 20-s full run's leg shapes less their projection onto the shipped leg basis: relative size
    in the Euclidean norm and in elastic energy, over the first second and the whole run, and where (which
    elements) the energy of the first second's residual sits."""
    ref = rm._load_full(TWO_LEGS, 20, 240.0)
    if ref is None:
        raise SystemExit("no cached two-leg 20-s full run")
    reds = rm._reductions(240.0, 1e-4, 1e-3, None)
    leg = crawler_meshes(rm.REFINED)[0]
    scene = crawler_scene(br.animations(20, 240.0)[TWO_LEGS][0], rm.REFINED, SimParams(), leg_reduction=reds[0],
                          disk_reduction=reds[1])
    shapes = rm.part_displacements(ReducedModel(scene), ref["positions"])[1:]
    v = reds[0].basis.reshape(3 * leg.num_nodes, -1)
    data = mesh_elements(leg)
    for label, u in (("first 1 s", np.concatenate([s[:first_frames] for s in shapes])),
                     ("all 20 s", np.concatenate(shapes))):
        flat = u.reshape(len(u), -1)
        e = flat - (flat @ v) @ v.T
        el_e = e.reshape(len(u), -1, 3)[:, leg.tets].reshape(len(u), leg.num_tets, 12)
        el_u = u[:, leg.tets].reshape(len(u), leg.num_tets, 12)
        energy = np.einsum("tei,eij,tej->e", el_e, data.stiffness, el_e)
        total_u = np.einsum("tei,eij,tej->", el_u, data.stiffness, el_u)
        print(f"{label}: residual {np.sqrt((e ** 2).sum() / (flat ** 2).sum()) * 100:.3f}% Euclidean, "
              f"{np.sqrt(energy.sum() / total_u) * 100:.2f}% in energy norm", flush=True)
        if label == "first 1 s":
            share = energy / energy.sum()
            top = np.argsort(share)[::-1]
            sole, ties = leg.node_sets["contact"], tie_nodes(scene, 1)
            x = leg.nodes[leg.tets].mean(axis=1)[:, 0]
            top1, top5 = share[top[:leg.num_tets // 100]].sum(), share[top[:leg.num_tets // 20]].sum()
            print("  energy share: elements on the sole "
                  f"{share[np.isin(leg.tets, sole).any(axis=1)].sum() * 100:.0f}%, at the tie nodes "
                  f"{share[np.isin(leg.tets, ties).any(axis=1)].sum() * 100:.0f}%, of the top 1% / 5% of elements "
                  f"{top1 * 100:.0f}% / {top5 * 100:.0f}%"
                  f"; top 20 elements at x = {np.round(np.sort(x[top[:20]]), 1).tolist()} mm "
                  f"(leg x {leg.nodes[:, 0].min():g}-{leg.nodes[:, 0].max():g} mm)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stage", choices=("galerkin", "residual"), default="galerkin")
    ap.add_argument("--mesh", choices=("refined", "default"), default="refined")
    ap.add_argument("--seconds", type=float, default=8.0, help="refined: the first this many seconds")
    ap.add_argument("--variants", default="ecsw,shipped,ties,ties_disk,ends40")
    a = ap.parse_args()
    names = [v for v in a.variants.split(",") if v]
    if a.stage == "residual":
        residual()
    elif a.mesh == "refined":
        refined(a.seconds, names)
    else:
        default(names)


if __name__ == "__main__":
    main()
