"""Diagnostics of the soft crawler's models: where a reduced model's error comes from, and what the meshes hold.

Usage:
    python bench/soft_fem/diagnose.py STAGE [--seconds S] [--only NAME]
        [--mode-tol M --hyper-tol E | --preset NAME] [--refine 2 --p-top 240] [...]

Stages that compare with the cached full-order runs of ``bench_reduction.py --stage full`` (same ``--seconds``,
mesh and friction solver), horizon by horizon as ``bench_reduction.py --stage accuracy`` does:

    projection   the full runs projected, part by part, onto a reduction's bases (least squares in each part's
                 frame): the closest frames any reduced model on those bases can represent, its error floor
    galerkin     the reduction's bases with every element at weight 1 (no hyperreduction); with
                 ``--oracle-tol T`` the bases first gain the POD (tolerance T) of the compared run's own part
                 shapes, which trains on the test: what the Galerkin model misses even then is not for
                 snapshots or modes to fix
    sensitivity  the full model against itself with one parameter changed (``--perturb NAME``, after
                 ``bench_reduction.py --stage full --perturb NAME``): the scale of a node error or a distance

Stages that run on their own:

    consistency  one reduced step against one full-order step from the same state inside the reduced span
                 (two legs, default mesh, the default bases plus the POD at 1e-6 of the full run's own shapes,
                 every element): the velocity change's relative difference at six steps, beside the bases'
                 own projection error, and the friction solver's Newton iterations (about a CPU-minute)
    cost         CPU per full-order step on the default and the refined mesh (six and two legs, the first
                 ``--steps`` steps, default 40, of the default map's animations: under 240 sim kPa)
    ramp         a leg clamped at its root on each mesh, its pressure ramped at the rate limit to ``--p-top``
                 (default 343.5) and held for ``--seconds``: tip deflection, the smallest element volume
                 relative to rest, and whether a step is flagged (where the refined leg stops holding)

Uses only public APIs of ``coopt_soft_fem``. Results are appended to ``bench/soft_fem/results/diagnosis.json``
(see ``bench_reduction.record``), each run with its machine and date.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_reduction as br  # noqa: E402
import numpy as np  # noqa: E402
from coopt_soft_fem.fem import model as model_module  # noqa: E402
from coopt_soft_fem.fem.contact import ContactParams  # noqa: E402
from coopt_soft_fem.fem.mesh import DEFAULT_LEG, LegGeometry, pneunet_leg  # noqa: E402
from coopt_soft_fem.fem.model import FullModel  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel  # noqa: E402
from coopt_soft_fem.fem.robot import crawler_meshes, crawler_scene  # noqa: E402
from coopt_soft_fem.fem.scene import Part, Scene, SimParams  # noqa: E402
from coopt_soft_fem.reduction.part import PartReduction  # noqa: E402
from coopt_soft_fem.reduction.pod import orthonormal_basis, pod_basis  # noqa: E402
from coopt_soft_fem.reduction.snapshots import animate  # noqa: E402

RESULTS = br.OUT / "diagnosis.json"


def part_displacements(model: ReducedModel, positions: np.ndarray) -> list[np.ndarray]:
    """Each part's displacements from rest in its own frame, ``(T, n_part, 3)``, of recorded world frames
    ``positions (T, N, 3)`` of the model's scene (the disk's nodes, then each leg's)."""
    out = []
    for i in range(len(model.scene.parts)):
        gi, g = model.where[i]
        grp = model.groups[gi]
        out.append((positions[:, model.offsets[i]:model.offsets[i + 1]] - grp.trans[g]) @ grp.rot[g] - grp.rest)
    return out


def projected_run(design, positions: np.ndarray, geom: LegGeometry, leg, disk) -> dict:
    """Recorded frames ``positions (T, N, 3)`` projected, part by part, onto the bases of ``leg`` and ``disk``
    (least squares in each part's frame), as a run ``{"positions", "centre"}`` (centre: the disk nodes' mean)."""
    model = ReducedModel(crawler_scene(design, geom, SimParams(), leg_reduction=leg, disk_reduction=disk))
    out = np.empty_like(positions)
    for i, local in enumerate(part_displacements(model, positions)):
        gi, g = model.where[i]
        grp = model.groups[gi]
        phi = grp.phi.reshape(-1, grp.m)
        q = np.linalg.lstsq(phi, local.reshape(len(positions), -1).T, rcond=None)[0]
        out[:, model.offsets[i]:model.offsets[i + 1]] = ((grp.rest + (phi @ q).T.reshape(len(positions), -1, 3))
                                                          @ grp.rot[g].T + grp.trans[g])
    return {"positions": out, "centre": out[:, model.offsets[0]:model.offsets[1]].mean(axis=1)}


def all_elements(basis: np.ndarray, mesh_key: str, mesh) -> PartReduction:
    """A basis with every element of ``mesh`` at weight 1 (the plain Galerkin model, no hyperreduction)."""
    return PartReduction(basis, np.arange(mesh.num_tets), np.ones(mesh.num_tets), mesh_key, {"kind": "all elements"})


def oracle_bases(design, positions: np.ndarray, geom: LegGeometry, leg, disk, tol: float,
                 params: SimParams | None = None) -> tuple[PartReduction, PartReduction]:
    """The bases of ``leg`` and ``disk`` plus the POD (at ``tol``) of each part's shapes in the recorded frames
    ``positions`` of ``design``, every element at weight 1."""
    leg_mesh, disk_mesh = crawler_meshes(geom)
    model = ReducedModel(crawler_scene(design, geom, params or SimParams(), leg, disk))
    shapes = part_displacements(model, positions)
    return tuple(all_elements(orthonormal_basis([red.basis, pod_basis(np.concatenate(own), tol)[0]]), red.mesh_key,
                              mesh) for red, own, mesh in ((leg, shapes[1:], leg_mesh), (disk, shapes[:1], disk_mesh)))


def compared(stage: str, args, make_other, what: str) -> None:
    """Compare, animation by animation, ``make_other(name, design, nreg, targets, ref)`` (a run) with the cached
    full run, and record the rows under ``<stage>_<S>s/<mesh>/<reduction>/<solver>``."""
    geom, p_top = br.mesh_of(args)
    rows = {}
    for name, (design, nreg, targets) in br.animations(args.seconds, p_top).items():
        ref = None if args.only and name != args.only else br.load_full(name, args.seconds, geom, p_top,
                                                                         partial=args.partial)
        if ref is not None:
            rows[name] = br.compare_over_time(name, ref, make_other(name, design, nreg, targets, ref), args.seconds,
                                              geom)
    label = args.perturb if stage == "sensitivity" else br.reduction_label(args.mode_tol, args.hyper_tol, args.preset)
    if stage == "galerkin" and args.oracle_tol is not None:
        label += f"_oracle{args.oracle_tol:g}"
    if rows:
        br.record(RESULTS, br.result_key(stage, args.seconds, geom, p_top, label), {"animations": rows}, what)


def projection(args) -> None:
    geom, p_top = br.mesh_of(args)
    leg, disk = br.reductions(geom, p_top, args.mode_tol, args.hyper_tol, args.preset)
    compared("projection", args, lambda name, design, nreg, targets, ref: projected_run(design, ref["positions"], geom,
                                                                                         leg, disk),
             "the full runs projected onto the reduction's bases (its error floor)")


def galerkin(args) -> None:
    geom, p_top = br.mesh_of(args)
    leg, disk = br.reductions(geom, p_top, args.mode_tol, args.hyper_tol, args.preset)
    leg_mesh, disk_mesh = crawler_meshes(geom)

    def run(name, design, nreg, targets, ref):
        if args.oracle_tol is None:
            reds = all_elements(leg.basis, leg.mesh_key, leg_mesh), all_elements(disk.basis, disk.mesh_key, disk_mesh)
        else:
            reds = oracle_bases(design, ref["positions"], geom, leg, disk, args.oracle_tol)
            print(f"{name}: oracle bases, {reds[0].num_modes} leg / {reds[1].num_modes} disk modes", flush=True)
        c0 = time.process_time()
        res = animate(design, nreg, targets, args.seconds, geom, SimParams(), rate=br.rate(p_top), every=br.FRAME_EVERY,
                      model_cls=ReducedModel, leg_reduction=reds[0], disk_reduction=reds[1])
        print(f"{name}: all-element Galerkin run, {time.process_time() - c0:.0f} s CPU", flush=True)
        return res

    oracle = "" if args.oracle_tol is None else f", plus the POD ({args.oracle_tol:g}) of the compared run's shapes"
    compared("galerkin", args, run, "the reduction's bases with every element at weight 1" + oracle)


def sensitivity(args) -> None:
    geom, p_top = br.mesh_of(args)
    if args.perturb is None:
        raise SystemExit("sensitivity needs --perturb NAME")

    def other(name, design, nreg, targets, ref):
        run = br.load_full(name, args.seconds, geom, p_top, args.perturb, partial=args.partial)
        if run is None:
            raise SystemExit(f"the perturbed full run of {name} is missing (see above)")
        return run

    compared("sensitivity", args, other, f"the full model against itself with {args.perturb}")


CONSISTENCY_STEPS = (20, 60, 150, 300, 450, 590)


def consistency(args, name: str = "two_legs_90deg", tol: float = 1e-6, steps: int = 600) -> None:
    """One reduced step against one full step from the same in-span state (see the module's docstring)."""
    params = SimParams(row_precision="double")
    design, nreg, targets = br.animations(6.0)[name]
    scene = crawler_scene(design, DEFAULT_LEG, params)
    scene.n_regulators = nreg
    full, h = FullModel(scene), params.dt
    states, pressures, p = [(full.x.copy(), full.v.copy())], [], np.zeros(nreg)
    for k in range(steps):
        p = p + np.clip(np.asarray(targets(k * h)) - p, -br.RATE * h, br.RATE * h)
        pressures.append(p.copy())
        if not full.step(p):
            raise SystemExit(f"full-order run unstable at step {k}: {full.reason}")
        states.append((full.x.copy(), full.v.copy()))
    leg, disk = br.reductions(DEFAULT_LEG, br.DEFAULT_P_TOP, args.mode_tol, args.hyper_tol, args.preset)
    reds = oracle_bases(design, np.array([x for x, _ in states]), DEFAULT_LEG, leg, disk, tol, params)
    red_scene = crawler_scene(design, DEFAULT_LEG, params, *reds)
    red_scene.n_regulators = nreg
    red = ReducedModel(red_scene)
    phi_world = np.zeros((3 * full.n, red.size))  # every part's basis in world axes: v = phi_world qd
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

    iterations: list[int] = []
    newton = model_module.newton_friction

    def counting_newton(*a, **kw):
        out = newton(*a, **kw)
        iterations.append(int(out[1]))
        return out

    result = {"animation": name, "leg_modes": reds[0].num_modes, "disk_modes": reds[1].num_modes, "steps": {}}
    model_module.newton_friction = counting_newton  # the full model's Newton iterations, step by step
    try:
        for k in CONSISTENCY_STEPS:
            q, qd = to_reduced(*states[k])
            red.q, red.qd = q.copy(), qd.copy()
            full.x, full.v = red.positions().copy(), (phi_world @ qd).reshape(-1, 3)
            v0 = full.v.ravel().copy()
            iterations.clear()
            if not (full.step(pressures[k]) and red.step(pressures[k])):
                raise SystemExit(f"step {k} unstable")
            dv_full = full.v.ravel() - v0
            scale = float(np.linalg.norm(dv_full))
            row = {"reduced_vs_full": float(np.linalg.norm(phi_world @ (red.qd - qd) - dv_full)) / scale,
                   "projection_of_full": float(np.linalg.norm(phi_world @ (phi_world.T @ dv_full) - dv_full)) / scale,
                   "newton_iterations": list(iterations)}
            result["steps"][str(k)] = row
            print(f"step {k}: reduced vs full {row['reduced_vs_full']:.2e}, projection of the full step "
                  f"{row['projection_of_full']:.2e}, Newton iterations {iterations}", flush=True)
    finally:
        model_module.newton_friction = newton
    br.record(RESULTS, f"consistency/default/{br.reduction_label(args.mode_tol, args.hyper_tol, args.preset)}"
              f"_oracle{tol:g}/{ContactParams().solver}", result,
              "one reduced step vs one full step from the same in-span state (two legs; relative to the step's "
              "velocity change)")


def cost(args) -> None:
    rows = {}
    for refine in (1, 2):
        for name in ("six_legs_two_groups", "two_legs_90deg"):
            # the default map on both meshes: 40 steps at the slew rate stay under 240 sim kPa
            design, nreg, targets = br.animations(6.0)[name]
            scene = crawler_scene(design, LegGeometry(refine=refine), SimParams())
            scene.n_regulators = nreg
            nodes = sum(part.mesh.num_nodes for part in scene.parts)
            cpu = br.step_cpu(FullModel(scene), nreg, targets, args.steps * scene.params.dt, br.RATE, warmup=0)
            rows[f"refine{refine}/{name}"] = {"nodes": nodes, "cpu_s_per_step": cpu / args.steps, "steps": args.steps}
            print(f"refine {refine}, {name}: {nodes} nodes, {cpu / args.steps * 1e3:.0f} ms CPU per full-order step",
                  flush=True)
    br.record(RESULTS, f"cost/full_order/{ContactParams().solver}", rows, "CPU per full-order step, both meshes")


def ramp(args) -> None:
    h, p_top = SimParams().dt, args.p_top if args.p_top is not None else br.DEFAULT_P_TOP
    rows = {}
    for refine in (1, 2):
        leg = pneunet_leg(LegGeometry(refine=refine))
        lifted = leg.transformed(np.eye(3), (0.0, 0.0, 50.0))
        model = FullModel(Scene([Part(lifted, regulator=0, fixed=leg.node_sets["root"])], params=SimParams()))
        rest = lifted.volumes()
        tip, p, flagged = leg.node_sets["tip"], 0.0, None
        steps = int(round(args.seconds / h))
        for k in range(steps):
            p = min(p_top, p + br.RATE * h)
            if not model.step(np.array([p])):
                flagged = {"time_s": model.time, "pressure": p, "reason": str(model.reason)}
                print(f"refine {refine}: flagged at t = {model.time:.2f} s, p = {p:.1f}: {model.reason}", flush=True)
                break
            if k % 15 == 0 or k == steps - 1:
                dz = float(model.x[tip, 2].mean() - lifted.nodes[tip, 2].mean())
                smallest = float(np.min(dataclasses.replace(lifted, nodes=model.x).volumes() / rest))
                rows[f"refine{refine}"] = {"tip_dz_mm": dz, "smallest_volume_of_rest": smallest, "time_s": (k + 1) * h}
                print(f"refine {refine}: t = {(k + 1) * h:.2f} s, p = {p:6.1f} sim kPa, tip dz = {dz:7.2f} mm, "
                      f"smallest element volume {smallest:.3f} of rest", flush=True)
        rows.setdefault(f"refine{refine}", {})["flagged"] = flagged
    br.record(RESULTS, f"ramp_{args.seconds:g}s/p{p_top:g}/clamped_leg/{ContactParams().solver}", rows,
              "a clamped leg ramped to the top pressure and held: last tip deflection and smallest element volume")


STAGES = {"projection": projection, "galerkin": galerkin, "sensitivity": sensitivity, "consistency": consistency,
          "cost": cost, "ramp": ramp}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("stage", choices=tuple(STAGES))
    ap.add_argument("--seconds", type=float, default=None, help="simulated seconds (default 6; ramp: 3)")
    br.add_mesh_and_reduction(ap)
    ap.add_argument("--perturb", default=None, choices=(*br.PERTURBATIONS, *br.MATERIAL_PERTURBATIONS),
                    help="sensitivity: the perturbed full runs to compare")
    ap.add_argument("--oracle-tol", type=float, default=None, help="galerkin: add the compared run's own shapes")
    ap.add_argument("--partial", action="store_true", help="also unfinished full runs (their checkpoints)")
    ap.add_argument("--steps", type=int, default=40, help="cost: full-order steps timed")
    args = ap.parse_args()
    if args.seconds is None:
        args.seconds = 3.0 if args.stage == "ramp" else 6.0
    STAGES[args.stage](args)


if __name__ == "__main__":
    from coopt_core.errors import CooptError

    try:
        main()
    except CooptError as err:  # a missing reduction names the command that builds it
        sys.exit(f"{Path(__file__).name}: error: {err}")
