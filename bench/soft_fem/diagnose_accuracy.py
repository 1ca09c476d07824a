"""Where the reduced model's error on the four test animations comes from (docs/soft_fem_results.md).

Usage:
    python bench/soft_fem/diagnose_accuracy.py [--stage projection|galerkin|ecsw|snapshots|drift|
        interfaces|ties|nodes_ties|root_ties|gait_snapshots|gaits|gaits_20s|distances_20s|
        sensitivity_<name>|stiffness_scale|oracle|consistency|presets|presets_20s|flexibility|plot|all]
        [--only VARIANT,...] [--out JSON]

Needs the cached full-order animations of ``bench_reduction.py --stage full`` (6 s each); the
default snapshots are collected once (about 6 CPU-minutes) and cached in ``$COOPT_SOFT_FEM_CACHE``
as ``snapshots_default.npz``. Stages:

- ``projection``: best error the shipped basis allows (full trajectories projected onto it);
- ``galerkin``: the shipped basis with all elements at weight 1 (no hyperreduction);
- ``ecsw``: the shipped snapshots with ECSW trained on 400 instead of 120 states;
- ``snapshots``: extra full-order snapshot designs (1-3 and 5 legs, none of the test designs;
  about 2.5 CPU-minutes, cached) added to the default ones, at mode tolerance 0.0032 and 0.001.

Stages on the cached 20-s full-order animations (``bench_reduction.py --stage full --seconds 20``):

- ``drift``: the shipped reduction's error at 6 and 20 s split into the whole robot's horizontal
  drift, its rigid motion and the rest (shape);
- ``interfaces``: the two-leg animation's first 2 s with every element at weight 1 and bases
  enriched by static modes (responses to unit point forces) at the tie nodes and the soles, or a
  full-order disk (identity basis): how much of the Galerkin error is the parts' interfaces and
  contact;
- ``ties``: the first 0.3 s of the two-leg animation, full and reduced order (about 10 CPU-s of
  full order), at three tie stiffnesses.

Tie modes (cached in ``$COOPT_SOFT_FEM_CACHE``; the slow halves of each run side by side as stages
``<tie>_ties_snapshots`` and ``<tie>_ties_full``, about 9 and 13 CPU-minutes):

- ``root_ties``: legs tied to the disk over their whole root block (``crawler_scene(tie="root")``)
  instead of 4 nodes: snapshots redone with the default recipe, POD and ECSW at the default and at
  finer tolerances (and a full-order disk), errors on the four 6-s animations against the full
  model with the same ties;
- ``nodes_ties``: the same variants for the shipped 4-node ties (their own default snapshots).

Richer snapshots (session 9; the slow half ``gait_snapshots``, about 19 CPU-minutes, cached):

- ``gaits``: the default snapshots plus 6-s full-order random crawling gaits of 10 designs with 3-6
  legs (:func:`~coopt_soft_fem.reduction.snapshots.random_gait_runs`: sine or square waves of
  random period and phase per leg, no leg layout of a test animation), POD and ECSW at the
  tolerances of :data:`GAIT_VARIANTS` (``--only`` picks some), errors on the four 6-s animations;
- ``gaits_20s``: the same on the 20-s animations (with the crawl distances);
- ``distances_20s``: the 20-s errors and crawl distances of the shipped reduction and of the finer
  leg basis from the default and from the richer snapshots;
- ``flexibility``: the shipped reduction with the flexibility its basis misses put in series with
  the ties and/or the floor contact (:class:`FlexCorrected`, a correction without extra modes);
- ``plot``: ``accuracy_vs_speed.png``, the worst and mean error of every reduction above against
  its speed-up over full order;
- ``sensitivity_<name>``: the full model against itself with a parameter a hair away
  (``bench_reduction.PERTURBATIONS``): the error no reduced model can be expected to beat; or with
  every Young's modulus 1% / 0.1% higher (``young_1e-2`` / ``young_1e-3``,
  ``bench_reduction.MATERIAL_PERTURBATIONS``): what a calibration error of that size does
  (13 CPU-minutes each for 6 s; ``--seconds 20`` for the 20-s animations, against the cached 20-s
  full-order runs, under keys ``sensitivity_20s/...``);
- ``stiffness_scale``: the shipped reduction with every ECSW weight (hence every elastic force and
  tangent; masses and pressure loads unchanged) scaled by ``1 + s`` for each ``s`` in
  :data:`STIFFNESS_SCALES`: whether its error is a bias in stiffness that a compliance correction
  could remove (a few CPU-minutes);
- ``oracle``: whether the reduced model's equations converge to the full model's: each animation on the
  shipped bases plus the POD (at each tolerance of :data:`ORACLE_TOLS`) of that animation's own
  full-order part shapes, every element at weight 1 (a diagnostic that trains on the test; no real
  reduction has these bases). With the compared run inside the span, a consistent Galerkin model
  reproduces it, so an error that does not fall with the tolerance is the reduced equations', not the
  basis's (a few CPU-minutes);
- ``consistency``: one reduced step against one full step from the same state inside the reduced model's
  span (two legs; bases as in ``oracle`` at 1e-6), without friction (the reduced step must be the
  Galerkin projection of the full step's linear system, to round-off) and with it (what the friction
  schedule's probing solve makes basis-dependent) (about a CPU-minute);
- ``presets`` / ``presets_20s``: the shipped default reduction and ``sim.preset=accurate`` on the four
  test animations over 6 s / 20 s (the 20-s full runs, about 5 CPU-minutes, are cached).

Adds its results to ``bench/soft_fem/results/accuracy_diagnosis.json`` (or ``--out``), re-reading it
before each write, so stages can run side by side.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import dataclasses  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_reduction as br  # noqa: E402
import friction_solver  # noqa: E402
from coopt_soft_fem.fem.mesh import LegGeometry  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel  # noqa: E402
from coopt_soft_fem.fem.robot import TIE_MODES, crawler_meshes, crawler_scene  # noqa: E402
from coopt_soft_fem.fem.scene import SimParams  # noqa: E402
from coopt_soft_fem.reduction import build as B  # noqa: E402
from coopt_soft_fem.reduction import ecsw as E  # noqa: E402
from coopt_soft_fem.reduction.part import PartReduction  # noqa: E402
from coopt_soft_fem.reduction.pod import orthonormal_basis, pod_basis  # noqa: E402
from coopt_soft_fem.reduction.presets import get_preset  # noqa: E402
from coopt_soft_fem.reduction.snapshots import animate  # noqa: E402

EXTRA_DESIGNS = [((1, 0, 0, 0, 0, 0, 0, 0), 0.5), ((1, 0, 0, 2, 0, 0, 0, 0), 0.5), ((1, 2, 0, 0, 0, 0, 0, 0), 0.5),
                 ((1, 2, 0, 3, 0, 4, 5, 0), 0.15), ((1, 2, 3, 0, 0, 0, 0, 0), 0.35)]


def evaluate(leg: PartReduction, dsk: PartReduction, full: dict, tie: str = "nodes", seconds: float = 6.0) -> dict:
    """Relative RMS node error (and distances) of a reduction on the four test animations."""
    out = {}
    for name, (design, nreg, targets) in br.animations(seconds).items():
        res = animate(design, nreg, targets, seconds, LegGeometry(), SimParams(), rate=br.RATE, every=5,
                      model_cls=ReducedModel, leg_reduction=leg, disk_reduction=dsk, tie=tie)
        m = br.metrics(full[name], res)
        out[name] = {k: m[k] for k in ("rel_rms", "distance_full_cm", "distance_reduced_cm", "distance_rel_err")}
    return out


def timed_evaluate(leg: PartReduction, dsk: PartReduction, full: dict, **kw) -> dict:
    """:func:`evaluate`, each animation's entry annotated with the reductions' sizes and the CPU
    seconds of all four reduced runs."""
    t0 = time.process_time()
    res = evaluate(leg, dsk, full, **kw)
    cpu = time.process_time() - t0
    for v in res.values():
        v.update(leg_modes=leg.num_modes, leg_elements=len(leg.elements), disk_modes=dsk.num_modes,
                 disk_elements=len(dsk.elements), cpu_s_all_four=cpu)
    return res


def project(sc, xf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Full-order positions ``xf (T, N, 3)`` of scene ``sc`` projected part by part onto its bases.

    Returns:
        ``(projected positions (T, N, 3), node offset of each part (parts + 1,))``.
    """
    off = np.cumsum([0] + [p.mesh.num_nodes for p in sc.parts])
    xp = np.empty_like(xf)
    for i, p in enumerate(sc.parts):
        loc = xf[:, off[i]:off[i + 1]] @ p.rotation
        d = (loc - p.mesh.nodes[None]).reshape(len(xf), -1)
        basis = p.reduction.basis.reshape(-1, p.reduction.num_modes)
        xp[:, off[i]:off[i + 1]] = (p.mesh.nodes[None] + ((d @ basis) @ basis.T).reshape(loc.shape)) @ p.rotation.T
    return xp, off


def projection(leg: PartReduction, dsk: PartReduction, full: dict) -> dict:
    """Relative RMS error of the full trajectories projected part by part onto the bases."""
    out = {}
    for name, (design, _, _) in br.animations(6.0).items():
        sc = crawler_scene(design, LegGeometry(), None, leg, dsk)
        xf = full[name]["positions"]
        xp, _ = project(sc, xf)
        disp = np.sqrt(np.mean(np.sum((xf - xf[0]) ** 2, axis=2)))
        out[name] = {"rel_rms": float(np.sqrt(np.mean(np.sum((xf - xp) ** 2, axis=2))) / disp)}
    return out


def cached_snapshots(name: str, **collect_kw) -> dict:
    """Full-order snapshots (:func:`~coopt_soft_fem.reduction.build.collect_snapshots` with
    ``collect_kw``), cached in ``$COOPT_SOFT_FEM_CACHE`` as ``<name>.npz``."""
    path = B.cache_dir() / f"{name}.npz"
    if path.exists():
        with np.load(path) as z:
            return {"leg": z["leg"], "disk": z["disk"]}
    t0 = time.process_time()
    snaps = B.collect_snapshots(LegGeometry(), 343.5, 600.0, **collect_kw)
    print(f"{name}: {time.process_time() - t0:.0f} s CPU", flush=True)
    np.savez_compressed(path, **snaps)
    return snaps


def extra_snapshots() -> dict:
    return cached_snapshots("snapshots_diagnosis_extra", designs=EXTRA_DESIGNS)


def gait_snapshots() -> dict:
    """Full-order snapshots of 10 random crawling gaits
    (:func:`~coopt_soft_fem.reduction.build.collect_gait_snapshots`, cached as ``snapshots_gaits_10.npz``,
    as ``build_reductions --preset accurate`` does; ~2 CPU-min a run)."""
    path = B.cache_dir() / "snapshots_gaits_10.npz"
    if path.exists():
        with np.load(path) as z:
            return {"leg": z["leg"], "disk": z["disk"]}
    snaps = B.collect_gait_snapshots(LegGeometry(), float(br.PMAP(np.array([90.0]))[0]), 10, rate=br.RATE)
    np.savez_compressed(path, **snaps)
    return snaps


def reduce(snaps: dict, mode_tol: float, hyper_tol: float, max_snapshots: int):
    leg, dsk = crawler_meshes(LegGeometry())
    return (B.reduce_part(leg, snaps["leg"], mode_tol, hyper_tol, max_snapshots),
            B.reduce_part(dsk, snaps["disk"], mode_tol, hyper_tol, max_snapshots))


def drift(leg: PartReduction, dsk: PartReduction, full20: dict) -> dict:
    """Relative RMS error at 6 and 20 s: all of it, without the mean horizontal offset, without the rigid motion."""
    out = {}
    anims = br.animations(20.0)
    for name, (design, nreg, targets) in anims.items():
        res = animate(design, nreg, targets, 20.0, LegGeometry(), SimParams(), rate=br.RATE, every=5,
                      model_cls=ReducedModel, leg_reduction=leg, disk_reduction=dsk)
        for secs in (6.0, 20.0):
            n = int(round(secs / SimParams().dt)) // 5
            out[f"{name}_{secs:g}s"] = br.error_split(full20[name]["positions"][:n], res["positions"][:n])
    return out


def static_modes(mesh, nodes: np.ndarray, dirs: tuple[int, ...] = (0, 1, 2), shift: float = 1e-4) -> np.ndarray:
    """Responses ``(n, 3, k)`` of a free part to unit point forces at ``nodes`` along ``dirs``.

    Solves ``(K + s M) u = e`` with the rest stiffness ``K`` and a small mass shift ``s`` (a free part's
    ``K`` is singular); ``s`` is ``shift`` times the ratio of the mean stiffness and mass diagonals.
    """
    n = mesh.num_nodes
    k = E.reduced_rest_stiffness(mesh, PartReduction.identity(mesh).basis)
    mass = np.repeat(mesh.lumped_masses(), 3)
    s = shift * float(np.mean(np.diag(k))) / float(np.mean(mass))
    rhs = np.zeros((3 * n, len(nodes) * len(dirs)))
    for j, node in enumerate(nodes):
        for i, d in enumerate(dirs):
            rhs[3 * node + d, j * len(dirs) + i] = 1.0
    return np.linalg.solve(k + s * np.diag(mass), rhs).reshape(n, 3, -1)


def enriched(red: PartReduction, mesh, extra: list[np.ndarray]) -> PartReduction:
    """``red``'s basis plus ``extra`` modes (orthonormalized), every element at weight 1."""
    return PartReduction(orthonormal_basis([red.basis, *extra]), np.arange(mesh.num_tets), np.ones(mesh.num_tets),
                         red.mesh_key, {})


def interfaces(leg: PartReduction, dsk: PartReduction, full20: dict, seconds: float = 2.0) -> dict:
    """The two-leg animation's error with bases enriched at the tie nodes and soles (all elements)."""
    lm, dm = crawler_meshes(LegGeometry())
    leg_ties = static_modes(lm, lm.node_sets["attach"])
    slots = np.concatenate([dm.node_sets[f"slot{k}"] for k in range(8)])
    contact = lm.node_sets["contact"]
    sole = contact[lm.nodes[contact, 2] < lm.nodes[:, 2].min() + 0.5]  # the bottom face
    variants = {
        "shipped": (leg, dsk),
        "all_elements": (enriched(leg, lm, []), enriched(dsk, dm, [])),
        "leg_tie_modes": (enriched(leg, lm, [leg_ties]), enriched(dsk, dm, [])),
        "leg_and_disk_tie_modes": (enriched(leg, lm, [leg_ties]), enriched(dsk, dm, [static_modes(dm, slots)])),
        "full_order_disk": (enriched(leg, lm, []), PartReduction.identity(dm)),
    }
    disk_ties = variants["leg_and_disk_tie_modes"][1]
    sole_xyz = static_modes(lm, sole)  # columns node by node, x, y, z: the z responses are every third
    variants["tie_modes_and_sole_z_modes"] = (enriched(leg, lm, [leg_ties, sole_xyz[:, :, 2::3]]), disk_ties)
    variants["tie_modes_and_sole_xyz_modes"] = (enriched(leg, lm, [leg_ties, sole_xyz]), disk_ties)
    design, nreg, targets = br.animations(20.0)["two_legs_90deg"]
    n = int(round(seconds / SimParams().dt)) // 5
    full = {k: v[:n] for k, v in full20["two_legs_90deg"].items()}
    sc = crawler_scene(design, LegGeometry(), None, leg, dsk)
    xp, off = project(sc, full["positions"])

    def tie_gaps(x: np.ndarray) -> np.ndarray:
        return np.stack([np.linalg.norm(x[:, off[a] + na] - x[:, off[b] + nb], axis=1)
                         for a, na, b, nb in sc.attachments], axis=1)

    gf, gp = tie_gaps(full["positions"]), tie_gaps(xp)
    out = {"projection": {
        "rel_rms": float(np.sqrt(np.mean(np.sum((full["positions"] - xp) ** 2, axis=2)))) /
        br.metrics(full, full)["motion_rms_mm"],
        "part_rms_mm": [float(np.sqrt(np.mean(np.sum((full["positions"] - xp)[:, off[i]:off[i + 1]] ** 2, axis=2))))
                        for i in range(len(sc.parts))],
        "tie_gap_full_mm": [float(gf.mean()), float(gf.max())],
        "tie_gap_projected_mm": [float(gp.mean()), float(gp.max())]}}
    for key, (lr, dr) in variants.items():
        c0 = time.process_time()
        res = animate(design, nreg, targets, seconds, LegGeometry(), SimParams(), rate=br.RATE, every=5,
                      model_cls=ReducedModel, leg_reduction=lr, disk_reduction=dr)
        err = np.linalg.norm(full["positions"][: len(res["positions"])] - res["positions"], axis=2)
        out[key] = br.metrics(full, res) | {
            "leg_modes": lr.num_modes, "disk_modes": dr.num_modes, "cpu_s": time.process_time() - c0,
            "disk_mean_l2_mm": float(err[:, : dm.num_nodes].mean()),
            "legs_mean_l2_mm": float(err[:, dm.num_nodes :].mean())}
    return out


def ties(leg: PartReduction, dsk: PartReduction, seconds: float = 0.3) -> dict:
    """Full against reduced order over the two-leg animation's settling at three tie stiffnesses."""
    design, nreg, targets = br.animations(20.0)["two_legs_90deg"]
    dm = crawler_meshes(LegGeometry())[1]
    out = {}
    for k_att in (2.0e3, 2.0e4, 2.0e5):
        prm = dataclasses.replace(SimParams(), attach_stiffness=k_att)
        full = animate(design, nreg, targets, seconds, LegGeometry(), prm, rate=br.RATE, every=5)
        res = animate(design, nreg, targets, seconds, LegGeometry(), prm, rate=br.RATE, every=5,
                      model_cls=ReducedModel, leg_reduction=leg, disk_reduction=dsk)
        err = np.linalg.norm(full["positions"] - res["positions"], axis=2)
        nd = dm.num_nodes
        out[f"k_att_{k_att:g}"] = br.metrics(full, res) | {
            "disk_mean_l2_mm": float(err[:, :nd].mean()), "legs_mean_l2_mm": float(err[:, nd:].mean()),
            "disk_z_full_mm": float(full["positions"][-1, :nd, 2].mean()),
            "disk_z_reduced_mm": float(res["positions"][-1, :nd, 2].mean())}
    return out


def tie_snapshots(tie: str) -> dict:
    """The default snapshot designs at full order with the given leg ties (cached; ``"nodes"`` is the
    shipped recipe's own snapshots)."""
    return cached_snapshots("snapshots_default" if tie == "nodes" else f"snapshots_{tie}_ties", tie=tie)


TIE_VARIANTS = {  # name: (leg mode tol, leg ECSW tol, disk mode tol or None for a full-order disk)
    "default_tolerances": (0.0032, 0.001, 0.0032),
    "disk_mode_3e-4": (0.0032, 0.001, 3e-4),
    "disk_mode_1e-4": (0.0032, 0.001, 1e-4),
    "disk_mode_1e-5": (0.0032, 0.001, 1e-5),
    "leg_mode_1e-3_disk_mode_1e-4": (0.001, 0.001, 1e-4),
    "full_order_disk": (0.0032, 0.001, None),
    "leg_mode_1e-3_full_order_disk": (0.001, 0.001, None),
}


def tie_study(tie: str) -> dict[str, dict]:
    """Reductions from the snapshots of one tie mode (default recipe; the tolerances of
    :data:`TIE_VARIANTS`), errors on the four 6-s animations against the full model with the same ties."""
    snaps, full = tie_snapshots(tie), br.run_full(6.0, tie=tie)
    lm, dm = crawler_meshes(LegGeometry())
    out = {}
    for name, (leg_tol, leg_hyper, disk_tol) in TIE_VARIANTS.items():
        leg = B.reduce_part(lm, snaps["leg"], leg_tol, leg_hyper)
        dsk = PartReduction.identity(dm) if disk_tol is None else B.reduce_part(dm, snaps["disk"], disk_tol, 0.001)
        out[name] = timed_evaluate(leg, dsk, full, tie=tie)
    return out


GAIT_VARIANTS = {  # name: per part (leg, disk): (mode tol, ECSW tol, ECSW training states; 0: all elements)
    "default_tolerances": ((0.0032, 0.001, 120), (0.0032, 0.001, 120)),
    "leg_mode_1e-3_disk_mode_1e-4": ((0.001, 0.001, 120), (1e-4, 0.001, 120)),
    "leg_mode_1e-3_disk_mode_1e-4_ecsw_400": ((0.001, 0.001, 400), (1e-4, 0.001, 400)),
    "leg_mode_3e-4_disk_mode_1e-4": ((3e-4, 0.001, 120), (1e-4, 0.001, 120)),
    "leg_mode_1e-4_disk_mode_1e-5": ((1e-4, 0.001, 120), (1e-5, 0.001, 120)),
    "leg_mode_1e-3_disk_mode_1e-4_all_elements": ((0.001, 0.001, 0), (1e-4, 0.001, 0)),
    "leg_mode_3e-4_disk_mode_1e-4_all_elements": ((3e-4, 0.001, 0), (1e-4, 0.001, 0)),
    "leg_mode_3e-4_all_leg_elements": ((3e-4, 0.001, 0), (1e-4, 0.001, 120)),
    "leg_mode_3e-4_leg_ecsw_1e-4": ((3e-4, 1e-4, 120), (1e-4, 0.001, 0)),
    "leg_mode_3e-4_leg_ecsw_1e-4_400": ((3e-4, 1e-4, 400), (1e-4, 0.001, 0)),
    "leg_mode_3e-4_leg_ecsw_3e-5_400": ((3e-4, 3e-5, 400), (1e-4, 0.001, 0)),
    "leg_mode_1e-4_all_elements": ((1e-4, 0.001, 0), (1e-4, 0.001, 0)),
    "leg_mode_1e-3_leg_ecsw_1e-4_400": ((0.001, 1e-4, 400), (1e-4, 0.001, 120)),
    "leg_mode_3e-4_leg_ecsw_3e-4_400": ((3e-4, 3e-4, 400), (1e-4, 0.001, 120)),
    "leg_mode_3e-4_leg_ecsw_1e-4_1000": ((3e-4, 1e-4, 1000), (1e-4, 0.001, 120)),
    "leg_mode_3e-4_leg_ecsw_3e-4_1000": ((3e-4, 3e-4, 1000), (1e-4, 0.001, 120)),
}


def _describe(part: tuple[float, float, int]) -> str:
    mode_tol, hyper_tol, states = part
    ecsw = "all elements" if not states else f"ECSW {hyper_tol:g} on {states} states"
    return f"mode tol {mode_tol:g}, {ecsw}"


def gait_variant_reductions(name: str) -> tuple[PartReduction, PartReduction]:
    """(leg, disk) reductions of :data:`GAIT_VARIANTS` ``name`` from the default plus gait snapshots."""
    base, gaits = tie_snapshots("nodes"), gait_snapshots()
    snaps = {k: np.concatenate([base[k], gaits[k]]) for k in base}
    lm, dm = crawler_meshes(LegGeometry())
    parts = []
    for mesh, part, (mode_tol, hyper_tol, states) in zip((lm, dm), ("leg", "disk"), GAIT_VARIANTS[name]):
        parts.append(B.reduce_part(mesh, snaps[part], mode_tol, hyper_tol, states))
    return parts[0], parts[1]


def gait_study(seconds: float = 6.0, only: list[str] | None = None) -> dict[str, dict]:
    """Reductions from the default snapshots plus :func:`gait_snapshots` at the tolerances of
    :data:`GAIT_VARIANTS`; errors on the four test animations."""
    full = br.run_full(seconds)
    out = {}
    for name in GAIT_VARIANTS:
        if only and name not in only:
            continue
        t0 = time.process_time()
        leg, dsk = gait_variant_reductions(name)
        print(f"{name}: reductions in {time.process_time() - t0:.0f} s CPU; leg {leg.num_modes} modes, "
              f"{len(leg.elements)} elements; disk {dsk.num_modes} modes, {len(dsk.elements)} elements", flush=True)
        out[name] = timed_evaluate(leg, dsk, full, seconds=seconds)
    return out


def distances_20s() -> dict[str, dict]:
    """20-s errors and crawl distances of the shipped reduction and of the finer leg basis (mode
    tolerance 0.001, disk 1e-4) from the default snapshots and from the default plus gait snapshots."""
    full = br.run_full(20.0)
    lm, dm = crawler_meshes(LegGeometry())
    base = tie_snapshots("nodes")
    gaits = {k: np.concatenate([base[k], v]) for k, v in gait_snapshots().items()}
    out = {"shipped": evaluate(*B.load_reductions(LegGeometry(), 0.0032, 0.001), full, seconds=20.0)}
    for name, snaps in (("default_snapshots_leg_mode_1e-3_disk_mode_1e-4", base),
                        ("gait_snapshots_leg_mode_1e-3_disk_mode_1e-4", gaits)):
        leg, dsk = B.reduce_part(lm, snaps["leg"], 0.001, 0.001), B.reduce_part(dm, snaps["disk"], 1e-4, 0.001)
        out[name] = evaluate(leg, dsk, full, seconds=20.0)
    return out


PERTURBATIONS = (*br.PERTURBATIONS, *br.MATERIAL_PERTURBATIONS)
STIFFNESS_SCALES = (-0.04, -0.02, -0.01, -0.003, 0.003, 0.01, 0.02)


def stiffness_scaled(red: PartReduction, scale: float) -> PartReduction:
    """``red`` with every ECSW weight times ``1 + scale``: the same reduced model with every Young's modulus
    scaled alike (corotational linear elasticity is linear in the moduli; masses and pressures do not use
    the weights)."""
    return dataclasses.replace(red, weights=np.asarray(red.weights) * (1.0 + scale))


ORACLE_TOLS = (1e-3, 1e-4, 1e-5, 1e-6)


def oracle_reductions(design, positions: np.ndarray, leg: PartReduction, dsk: PartReduction, tol: float,
                      params: SimParams | None = None) -> tuple[PartReduction, PartReduction]:
    """The leg's and the disk's bases plus the POD (at ``tol``) of the part shapes in the recorded frames
    ``positions (T, N, 3)`` of design ``design``, every element at weight 1."""
    from refined_mesh import part_displacements

    leg_mesh, disk_mesh = crawler_meshes(LegGeometry())
    model = ReducedModel(crawler_scene(design, LegGeometry(), params or SimParams(), leg, dsk))
    shapes = part_displacements(model, positions)
    leg_red, disk_red = (PartReduction(orthonormal_basis([red.basis, pod_basis(np.concatenate(own), tol)[0]]),
                                       np.arange(mesh.num_tets), np.ones(mesh.num_tets), red.mesh_key)
                         for red, own, mesh in ((leg, shapes[1:], leg_mesh), (dsk, shapes[:1], disk_mesh)))
    return leg_red, disk_red


def oracle_galerkin(leg: PartReduction, dsk: PartReduction, full: dict, tol: float) -> dict:
    """Each 6-s animation on the bases of ``leg`` and ``dsk`` plus the POD (at ``tol``) of the part shapes
    of its own full-order run ``full[name]``, every element at weight 1, against that run."""
    out = {}
    for name, (design, nreg, targets) in br.animations(6.0).items():
        reds = oracle_reductions(design, full[name]["positions"], leg, dsk, tol)
        c0 = time.process_time()
        res = animate(design, nreg, targets, 6.0, LegGeometry(), SimParams(), rate=br.RATE, every=5,
                      model_cls=ReducedModel, leg_reduction=reds[0], disk_reduction=reds[1])
        m = br.metrics(full[name], res)
        out[name] = {k: m[k] for k in ("rel_rms", "distance_full_cm", "distance_reduced_cm", "distance_rel_err")}
        out[name].update(leg_modes=reds[0].num_modes, disk_modes=reds[1].num_modes,
                         cpu_s=time.process_time() - c0, unstable=bool(res["unstable"]))
        print(f"oracle {tol:g} {name}: {reds[0].num_modes} leg / {reds[1].num_modes} disk modes, "
              f"node error {m['rel_rms'] * 100:.3f}%", flush=True)
    return out


CONSISTENCY_STEPS = (20, 60, 150, 300, 450, 590)


def consistency(leg: PartReduction, dsk: PartReduction, name: str = "two_legs_90deg", tol: float = 1e-6,
                friction: float = 1.2, steps: int = 600) -> dict:
    """One reduced step against one full-order step from the same state, inside the reduced model's span.

    The full model runs ``steps`` steps of animation ``name`` (default mesh, Coulomb coefficient
    ``friction``); the bases are the shipped ones plus the POD of that run's shapes at ``tol``, every
    element at weight 1 (:func:`oracle_reductions`). At each of :data:`CONSISTENCY_STEPS` the recorded state
    is projected onto the bases (so both models start from the same, representable state) and stepped by
    both. Without friction, the reduced velocity change must be the Galerkin solution of the full step's
    linear system projected onto the world-frame bases (``Phi^T A Phi dq = Phi^T b``): a consistent reduced
    model leaves only round-off (the check that found the floor damping counted twice). With friction,
    each model sets its friction coefficients from its own probing solve, so the difference is how much the
    friction schedule depends on the basis. With ``COOPT_BENCH_FRICTION_SOLVER=newton`` both models solve
    the friction law itself (:func:`~coopt_soft_fem.fem.contact.newton_friction`), and the Galerkin columns
    are left out where friction acts (the full step is then no single linear system). Relative figures are
    of the step's velocity change."""
    import scipy.sparse as sp
    from coopt_soft_fem.fem import model as model_module
    from coopt_soft_fem.fem.contact import ContactParams
    from coopt_soft_fem.fem.model import FullModel

    params = SimParams(contact=ContactParams(friction=friction), row_precision="double")
    design, nreg, targets = br.animations(6.0)[name]
    scene = crawler_scene(design, LegGeometry(), params)
    scene.n_regulators = nreg
    full, h = FullModel(scene), params.dt
    states, pressures, p = [(full.x.copy(), full.v.copy())], [], np.zeros(nreg)
    for k in range(steps):
        p = p + np.clip(np.asarray(targets(k * h)) - p, -br.RATE * h, br.RATE * h)
        pressures.append(p.copy())
        if not full.step(p):
            raise SystemExit(f"full-order run unstable at step {k}: {full.reason}")
        states.append((full.x.copy(), full.v.copy()))
    reds = oracle_reductions(design, np.array([x for x, _ in states]), leg, dsk, tol, params)
    red_scene = crawler_scene(design, LegGeometry(), params, *reds)
    red_scene.n_regulators = nreg
    red = ReducedModel(red_scene)
    # world-frame basis of every part: v = phi_world qd, x = rest + phi_world q in each part's frame
    phi_world = np.zeros((3 * full.n, red.size))
    for i in range(len(red.scene.parts)):
        gi, g = red.where[i]
        grp = red.groups[gi]
        rows = slice(3 * red.offsets[i], 3 * red.offsets[i + 1])
        phi_world[rows, grp.idx[g]] = np.einsum("ij,njm->nim", grp.rot[g], grp.phi).reshape(-1, grp.m)

    def to_reduced(x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, qd = np.zeros(red.size), np.zeros(red.size)
        for i in range(len(red.scene.parts)):
            gi, g = red.where[i]
            grp = red.groups[gi]
            part = slice(red.offsets[i], red.offsets[i + 1])
            phi = grp.phi.reshape(-1, grp.m)
            q[grp.idx[g]] = phi.T @ ((x[part] - grp.trans[g]) @ grp.rot[g] - grp.rest).ravel()
            qd[grp.idx[g]] = phi.T @ (v[part] @ grp.rot[g]).ravel()
        return q, qd

    out = {"leg_modes": reds[0].num_modes, "disk_modes": reds[1].num_modes, "friction": friction, "steps": {}}
    coefficients: list[np.ndarray] = []
    schedule = model_module.friction_schedule

    def recording_schedule(*args, **kwargs) -> np.ndarray:
        coefficients.append(schedule(*args, **kwargs))
        return coefficients[-1]

    model_module.friction_schedule = recording_schedule  # the full step's friction coefficients, for Galerkin
    for k in CONSISTENCY_STEPS:
        q, qd = to_reduced(*states[k])
        red.q, red.qd = q.copy(), qd.copy()
        full.x, full.v = red.positions().copy(), (phi_world @ qd).reshape(-1, 3)
        data, rhs, contact = full._linear_system(pressures[k], h)
        v0 = full.v.ravel().copy()
        coefficients.clear()
        if not (full.step(pressures[k]) and red.step(pressures[k])):
            raise SystemExit(f"step {k} unstable")
        if coefficients:  # the full step's friction, as _trial adds it to the x and y rows of the sliding nodes
            act = full.contact_nodes[contact.active]
            rows, c2 = np.concatenate([3 * act, 3 * act + 1]), np.tile(coefficients[-1], 2)
            data, rhs = data.copy(), rhs.copy()
            data[full._pos_diag[rows]] += h * c2
            rhs[rows] -= h * c2 * v0[rows]
        matrix = sp.csr_matrix(full._matrix(data))
        dv_full, dq_red = full.v.ravel() - v0, red.qd - qd
        dq_galerkin = np.linalg.solve(phi_world.T @ (matrix @ phi_world), phi_world.T @ rhs)
        scale = float(np.linalg.norm(dv_full))

        def rel(dv: np.ndarray, scale: float = scale) -> float:
            return float(np.linalg.norm(dv)) / scale

        row = {"dv_norm": scale,
               "reduced_vs_full": rel(phi_world @ dq_red - dv_full),
               "projection_of_full": rel(phi_world @ (phi_world.T @ dv_full) - dv_full)}
        if params.contact.solver == "schedule" or friction == 0.0:
            row |= {"galerkin_vs_full": rel(phi_world @ dq_galerkin - dv_full),
                    "reduced_vs_galerkin": rel(phi_world @ (dq_red - dq_galerkin))}
        out["steps"][str(k)] = row
        print(f"mu {friction:g}, step {k}: " + ", ".join(f"{key} {val:.2e}" for key, val in row.items()), flush=True)
    model_module.friction_schedule = schedule
    return out


def sensitivity(name: str, seconds: float = 6.0) -> dict:
    """The full model against itself with :func:`bench_reduction.perturbed` ``(name)``: the node error and
    distances no reduced model can be expected to beat on these animations, or (a material change) what a
    calibration error of that size does (about 3 CPU-minutes an animation)."""
    params, model_cls = br.perturbed(name)
    ref, out = br.run_full(seconds), {}
    for anim, (design, nreg, targets) in br.animations(seconds).items():
        t0 = time.process_time()
        res = animate(design, nreg, targets, seconds, LegGeometry(), params, rate=br.RATE, every=5, model_cls=model_cls)
        m = br.metrics(ref[anim], res)
        out[anim] = {k: m[k] for k in ("rel_rms", "distance_full_cm", "distance_reduced_cm", "distance_rel_err")}
        out[anim]["cpu_s"] = time.process_time() - t0
        print(anim, out[anim], flush=True)
    return out


def plot_tradeoff(report: dict, path: Path) -> None:
    """Worst and mean node error of the four 6-s animations against the speed-up over full order
    (the full model's CPU from the ``sensitivity`` runs), for every reduction in ``report`` that
    records its CPU time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    full_cpu = sum(v["cpu_s"] for v in report["sensitivity/gravity_1e-6"]["result"].values())
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for prefix, colour in (("nodes_ties/", "tab:gray"), ("root_ties/", "tab:olive"), ("gaits/", "tab:blue")):
        for key, entry in report.items():
            res = entry["result"]
            if not key.startswith(prefix) or "cpu_s_all_four" not in next(iter(res.values())):
                continue
            errs = [v["rel_rms"] * 100 for v in res.values()]
            first = next(iter(res.values()))
            speed = full_cpu / first["cpu_s_all_four"]
            ax.plot([speed, speed], [np.mean(errs), max(errs)], color=colour, lw=1)
            ax.scatter([speed], [max(errs)], color=colour, s=18)
            ax.annotate(f"{first['leg_modes']}/{first['leg_elements']}", (speed, max(errs)), fontsize=6,
                        xytext=(3, 2), textcoords="offset points")
        ax.scatter([], [], color=colour, label={"nodes_ties/": "default snapshots, 4-node ties",
                                                "root_ties/": "root-block ties",
                                                "gaits/": "default + 10 random gaits"}[prefix])
    ax.axhline(2.0, color="tab:red", ls="--", lw=1, label="target 2%")
    ax.axvline(50.0, color="tab:red", ls=":", lw=1, label="target 50x")
    ax.set_xscale("log")
    ax.set_xlabel("speed-up over full order (CPU, four 6-s animations)")
    ax.set_ylabel("rel. RMS node error, % (dot: worst of 4, line: to mean)")
    ax.set_title("Reduced soft crawler: accuracy against speed (labels: leg modes / leg elements)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


def residual_flexibility(mesh, red: PartReduction, shift: float) -> np.ndarray:
    """Flexibility ``(n, 3, n, 3)`` the basis misses: ``A^-1 - Phi (Phi^T A Phi)^-1 Phi^T``, ``A = K + s M``.

    The six rigid modes join the basis first (rigid motion is not local compliance).
    """
    n = mesh.num_nodes
    a = E.reduced_rest_stiffness(mesh, PartReduction.identity(mesh).basis)
    a += shift * np.diag(np.repeat(mesh.lumped_masses(), 3))
    x = mesh.nodes - mesh.nodes.mean(axis=0)
    rigid = np.zeros((n, 3, 6))
    rigid[:, [0, 1, 2], [0, 1, 2]] = 1.0
    for c, (i, j) in enumerate([(1, 2), (2, 0), (0, 1)]):
        rigid[:, i, 3 + c], rigid[:, j, 3 + c] = -x[:, j], x[:, i]
    phi = orthonormal_basis([red.basis, rigid]).reshape(3 * n, -1)
    g = np.linalg.inv(a) - phi @ np.linalg.solve(phi.T @ a @ phi, phi.T)
    return (0.5 * (g + g.T)).reshape(n, 3, n, 3)


class FlexCorrected(ReducedModel):
    """The reduced model with the missing flexibility ``scale * G`` put in series with the ties
    (per leg, ``W = (I / k + G_ties)^-1`` instead of ``k``) and/or the floor contact (the normal
    forces of a part's touching nodes ``(I + k G_zz)^-1`` times the uncorrected ones, nodes pulled
    off the floor dropped), ``G`` from :func:`residual_flexibility` with the step's shift
    ``(1 + h a) / (h^2 + h b)``. A DOF-free static correction, as in residual-flexibility
    substructuring."""

    ties_on, contact_on, scale = True, True, 1.0

    def __init__(self, scene) -> None:
        super().__init__(scene)
        prm = scene.params
        shift = (1 + prm.dt * prm.rayleigh_mass) / (prm.dt ** 2 + prm.dt * prm.rayleigh_stiffness)
        per_part: dict[tuple[int, int], np.ndarray] = {}  # one per mesh and reduction (every leg shares one)
        for p in scene.parts:
            key = (id(p.mesh), id(p.reduction))
            if key not in per_part:
                per_part[key] = self.scale * residual_flexibility(p.mesh, p.reduction, shift)
        self.flex = [per_part[(id(p.mesh), id(p.reduction))] for p in scene.parts]
        if self.ties_on:
            self._flexible_ties()
        if self.contact_on:  # world z-z flexibility among each contact stack row's contact nodes
            self.gzz = []
            for gi in self.contact.spans:
                for g, part in enumerate(self.members[gi]):
                    sn, rz = self.scene.parts[part].mesh.node_sets["contact"], self.groups[gi].rot[g][2]
                    gp = self.flex[part][np.ix_(sn, range(3), sn, range(3))]
                    self.gzz.append(np.einsum("i,aibj,j->ab", rz, gp, rz))
            self.contact.normal = self._flexible_contact

    def _flexible_ties(self) -> None:
        ties, k = self.scene.ties(), self.scene.params.attach_stiffness
        j, d0 = self.tie_rows()
        k_att, f_att0 = np.zeros((self.size, self.size)), np.zeros(self.size)
        by_leg: dict[int, list[int]] = {}
        for r, t in enumerate(ties):
            by_leg.setdefault(t.part_a if t.part_a else t.part_b, []).append(r)
        for rows in by_leg.values():
            gt = np.zeros((3 * len(rows), 3 * len(rows)))
            ends = [[(t.part_a, t.node_a, 1.0)] + [(t.part_b, b, -w) for b, w in zip(t.nodes_b, t.weights_b)]
                    for t in (ties[r] for r in rows)]
            for i, ei in enumerate(ends):
                for jj, ej in enumerate(ends):
                    for pa, na, wa in ei:
                        for pb, nb, wb in ej:
                            if pa == pb:
                                rot = np.asarray(self.scene.parts[pa].rotation)
                                blk = rot @ self.flex[pa][na, :, nb] @ rot.T
                                gt[3 * i:3 * i + 3, 3 * jj:3 * jj + 3] += wa * wb * blk
            w = np.linalg.inv(np.eye(len(gt)) / k + gt)
            sel = np.concatenate([np.arange(3 * r, 3 * r + 3) for r in rows])
            k_att += j[sel].T @ (0.5 * (w + w.T)) @ j[sel]
            f_att0 -= j[sel].T @ (0.5 * (w + w.T)) @ d0[sel]
        self.set_tie_stiffness(k_att, f_att0)

    def _flexible_contact(self, q: np.ndarray, qd: np.ndarray, ctp, h: float):
        c = self.contact
        if not c.P:
            return None
        c.qq[:, :, 0], c.qq[:, :, 1] = q[c.index], qd[c.index]
        z = c.rest_z + np.einsum("pnm,pm->pn", c.phz, c.qq[:, :, 0])
        vz = np.einsum("pnm,pm->pn", c.phz, c.qq[:, :, 1])
        kmax = int((z < ctp.floor_z).sum(axis=1).max())
        if kmax == 0:
            return None
        k, damp = ctp.stiffness, ctp.damping
        rxy, fn, v0 = np.zeros((c.P, 2 * kmax, c.m)), np.zeros((c.P, kmax)), np.zeros((c.P, kmax, 2))
        force, kmat = np.zeros((c.P, c.m)), np.zeros((c.P, c.m, c.m))
        for p, gzz in enumerate(self.gzz):
            act = np.flatnonzero(z[p] < ctp.floor_z)
            while len(act):
                soft = np.linalg.inv(np.eye(len(act)) + k * gzz[np.ix_(act, act)])
                fpen = soft @ (k * (ctp.floor_z - z[p, act]))
                if (fpen >= 0).all():
                    break
                act = act[fpen >= 0]
            if not len(act):
                continue
            ph, na = c.phz[p, act], len(act)
            force[p] = ph.T @ (soft @ (k * (ctp.floor_z - z[p, act]) - damp * vz[p, act]))
            kmat[p] = ph.T @ soft @ ph * (k * h * h + damp * h)
            fn[p, :na] = fpen
            rxy[p, 0:2 * na:2], rxy[p, 1:2 * na:2] = c.phxy[p, act, 0], c.phxy[p, act, 1]
            v0[p, :na] = np.einsum("kdm,m->kd", c.phxy[p, act], c.qq[p, :, 1])
        return force, kmat, (rxy, fn, v0)


def flexibility_study(full: dict) -> dict[str, dict]:
    """The shipped reduction with the residual-flexibility correction of ties, contact or both."""
    leg, dsk = B.load_reductions(LegGeometry(), 0.0032, 0.001)
    out = {}
    for ties_on, contact_on, name in ((True, False, "ties"), (False, True, "contact"), (True, True, "both")):
        for scale in (1.0, 0.3, 0.1, 0.03):
            model = type("Flex", (FlexCorrected,), {"ties_on": ties_on, "contact_on": contact_on, "scale": scale})
            res = {}
            for anim, (design, nreg, targets) in br.animations(6.0).items():
                run = animate(design, nreg, targets, 6.0, LegGeometry(), SimParams(), rate=br.RATE, every=5,
                              model_cls=model, leg_reduction=leg, disk_reduction=dsk)
                m = br.metrics(full[anim], run)
                res[anim] = {"rel_rms": m["rel_rms"], "distance_rel_err": m["distance_rel_err"],
                             "unstable": bool(run["unstable"])}
            out[f"{name}_x{scale:g}"] = res
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stage", default="all")
    ap.add_argument("--out", default=str(br.OUT / "accuracy_diagnosis.json"), help="JSON report to add to")
    ap.add_argument("--only", default="", help="gaits: comma-separated GAIT_VARIANTS to run (default all)")
    ap.add_argument("--seconds", type=float, default=6.0, help="sensitivity_<name>: length of the animations (s)")
    args = ap.parse_args()
    leg, dsk = B.load_reductions(LegGeometry(), 0.0032, 0.001)
    path = Path(args.out)

    def put(key: str, value: dict, info: str) -> None:
        report = json.loads(path.read_text()) if path.exists() else {}  # re-read: stages may run side by side
        report[key] = {"what": info, "result": value}
        print(key, {k: round(v["rel_rms"] * 100, 2) for k, v in value.items()}, flush=True)
        path.write_text(json.dumps(report, indent=2))

    if args.stage in ("all", "projection", "galerkin", "ecsw", "snapshots"):
        full = br.run_full(6.0)
    if args.stage in ("all", "projection"):
        put("projection", projection(leg, dsk, full), "full trajectories projected onto the shipped bases")
        put("shipped", evaluate(leg, dsk, full), "shipped reduction (36 modes, 147 elements)")
    if args.stage in ("all", "galerkin"):
        lm, dm = crawler_meshes(LegGeometry())
        allel = (PartReduction(leg.basis, np.arange(lm.num_tets), np.ones(lm.num_tets), leg.mesh_key),
                 PartReduction(dsk.basis, np.arange(dm.num_tets), np.ones(dm.num_tets), dsk.mesh_key))
        put("all_elements", evaluate(*allel, full), "shipped bases, every element at weight 1 (no ECSW)")
    if args.stage in ("all", "ecsw"):
        red = reduce(tie_snapshots("nodes"), 0.0032, 0.001, 400)
        put("ecsw_400_states", evaluate(*red, full),
            f"default snapshots, ECSW on 400 states: {red[0].num_modes} modes, {len(red[0].elements)} elements")
    if args.stage in ("all", "snapshots"):
        base, extra = tie_snapshots("nodes"), extra_snapshots()
        snaps = {k: np.concatenate([base[k], extra[k]]) for k in base}
        for mt in (0.0032, 0.001):
            red = reduce(snaps, mt, 0.001, 400)
            put(f"extra_designs_mode_{mt:g}", evaluate(*red, full),
                f"default + 5 extra snapshot designs, mode tol {mt:g}, ECSW 400 states: {red[0].num_modes} modes, "
                f"{len(red[0].elements)} elements")
    if args.stage in ("all", "drift", "interfaces"):
        full20 = br.run_full(20.0)
    if args.stage in ("all", "drift"):
        put("drift", drift(leg, dsk, full20), "shipped reduction, error without the horizontal drift / rigid motion")
    if args.stage in ("all", "interfaces"):
        put("interfaces", interfaces(leg, dsk, full20), "two legs, 2 s, every element at weight 1, enriched bases")
    if args.stage in ("all", "ties"):
        put("ties", ties(leg, dsk), "two legs, first 0.3 s, full and reduced order at three tie stiffnesses")
    if args.stage == "flexibility":
        for name, value in flexibility_study(br.run_full(6.0)).items():
            put(f"flexibility/{name}", value, "shipped reduction, residual flexibility (times the scale) in "
                "series with the ties and/or the floor contact (FlexCorrected), 6 s")
    if args.stage == "gait_snapshots":
        gait_snapshots()
    if args.stage == "distances_20s":
        for name, value in distances_20s().items():
            put(f"distances_20s/{name}", value, "20-s test animations: node error and crawl distances")
    for name in PERTURBATIONS:
        if args.stage == f"sensitivity_{name}":
            horizon = "" if args.seconds == 6.0 else f"_{args.seconds:g}s"
            put(f"sensitivity{horizon}/{name}{friction_solver.tag()}", sensitivity(name, args.seconds),
                f"full order against full order with {name} ({args.seconds:g} s), friction {friction_solver.solver()}; "
                "distance_reduced_cm is the perturbed run's")
    if args.stage == "stiffness_scale":
        full = br.run_full(6.0)
        for scale in STIFFNESS_SCALES:
            scaled = evaluate(stiffness_scaled(leg, scale), stiffness_scaled(dsk, scale), full)
            put(f"stiffness_scale/{scale:+g}", scaled,
                f"shipped reduction, every ECSW weight (elastic force and tangent) times 1 {scale:+g} (6 s)")
    if args.stage == "oracle":
        full = br.run_full(6.0)
        for tol in ORACLE_TOLS:
            put(f"oracle_galerkin/{tol:g}", oracle_galerkin(leg, dsk, full, tol),
                f"shipped bases plus the POD (tolerance {tol:g}) of each animation's own full-order shapes, "
                "all elements at weight 1 (6 s)")
    if args.stage == "consistency":
        report = json.loads(path.read_text()) if path.exists() else {}
        report["consistency" + friction_solver.tag()] = {
            "what": "one reduced step vs one full step from the same in-span state (two legs, shipped bases + POD "
                    "1e-6 of the run's own shapes, all elements); relative to the step's velocity change",
            "result": {f"mu_{mu:g}": consistency(leg, dsk, friction=mu) for mu in (0.0, 1.2)}}
        path.write_text(json.dumps(report, indent=2))
    for stage, seconds in (("presets", 6.0), ("presets_20s", 20.0)):
        if args.stage == stage:
            full = br.run_full(seconds)
            for name, preset in (("default", None), ("accurate", get_preset("accurate"))):
                reds = B.load_reductions(LegGeometry(), preset=preset)
                put(f"{stage}/{name}{friction_solver.tag()}", evaluate(*reds, full, seconds=seconds),
                    f"sim.preset={name} on the test animations ({seconds:g} s), friction {friction_solver.solver()}")
    if args.stage == "plot":
        plot_tradeoff(json.loads(path.read_text()), br.OUT / "accuracy_vs_speed.png")
    for stage, seconds in (("gaits", 6.0), ("gaits_20s", 20.0)):
        if args.stage == stage:
            for name, value in gait_study(seconds, only=[v for v in args.only.split(",") if v]).items():
                leg_part, disk_part = GAIT_VARIANTS[name]
                put(f"{stage}/{name}", value, f"default + 10 random-gait snapshot designs, {seconds:g} s; leg "
                    f"{_describe(leg_part)}; disk {_describe(disk_part)}")
    for tie in TIE_MODES:
        if args.stage == f"{tie}_ties_snapshots":  # the slow halves of {tie}_ties, to run side by side
            tie_snapshots(tie)
        if args.stage == f"{tie}_ties_full":
            br.run_full(6.0, tie=tie)
        if args.stage in ("all", f"{tie}_ties"):
            for name, value in tie_study(tie).items():
                leg_tol, leg_hyper, disk_tol = TIE_VARIANTS[name]
                disk = "full order" if disk_tol is None else f"mode tol {disk_tol:g}"
                put(f"{tie}_ties/{name}", value, f"legs tied by tie={tie!r}, own snapshots, 6 s; leg mode tol "
                    f"{leg_tol:g}, ECSW {leg_hyper:g}; disk {disk}")

if __name__ == "__main__":
    main()
