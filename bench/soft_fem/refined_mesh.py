"""The refined leg mesh (``LegGeometry.refine``): full-order cost per step, and a clamped-leg ramp.

Usage:
    python bench/soft_fem/refined_mesh.py --stage cost [--steps 40]
    python bench/soft_fem/refined_mesh.py --stage ramp [--p-top 343.5] [--seconds 1.5]
    python bench/soft_fem/refined_mesh.py --stage rig
    python bench/soft_fem/refined_mesh.py --stage full --p-top 240 [--only NAME] [--seconds 6]
    python bench/soft_fem/refined_mesh.py --stage snapshots --p-top 240 [--only INDEX]
    python bench/soft_fem/refined_mesh.py --stage gait_snapshots --p-top 240 [--gaits N] [--only INDEX]
    python -m coopt_soft_fem.build_reductions --refine 2 --p-max 240 [--mode-tol M --hyper-tol E | --preset P]
    python bench/soft_fem/refined_mesh.py --stage accuracy --p-top 240 [--mode-tol M --hyper-tol E | --preset P]
    python bench/soft_fem/refined_mesh.py --stage speed --p-top 240 [... the same] [--seconds 1]
    python bench/soft_fem/refined_mesh.py --stage growth --p-top 240 [...] [--seconds 20] [--only N] [--partial]
    python bench/soft_fem/refined_mesh.py --stage full --p-top 240 --seconds 20 --only NAME --perturb friction_1e-3
        (or young_1e-2: every Young's modulus 1% higher)
    python bench/soft_fem/refined_mesh.py --stage sensitivity --p-top 240 [--seconds 20] [--perturb NAME] [--partial]
    python bench/soft_fem/refined_mesh.py --stage growth_figure [--seconds 20] --keys KEY,KEY [--labels A,B]
        [--tag NAME]
    python bench/soft_fem/refined_mesh.py --stage slip --p-top 240 [...] [--seconds 20] --only NAME [--partial]
    python bench/soft_fem/refined_mesh.py --stage projection --p-top 240 [...] [--seconds 20] [--only NAME]
    python bench/soft_fem/refined_mesh.py --stage galerkin --p-top 240 [...] [--seconds 20] [--only NAME]
        [--oracle-tol T]
    python bench/soft_fem/refined_mesh.py --stage build_variant --p-top 240 --leg-mode-tol L --disk-mode-tol D
        [--leg-hyper-tol E --disk-hyper-tol F] [--gaits N] [--ecsw-states S]

``cost``: CPU seconds per full-order step on the default and the refine=2 mesh, for the six-leg and
the two-leg test animations (their first ``steps`` steps). ``ramp``: a leg clamped at its root, gravity
on, its pressure ramped at the rate limit to the top of the default pressure map (343.5 sim kPa) and
held: tip deflection along the way, and whether (and when) a step is flagged. ``rig``: the
calibration's quasi-static bending rig (:class:`~coopt_soft_fem.calibrate.BendingRig`, 12 levels up to
343.5 sim kPa) on both meshes: the bending curve, or where the refined leg fails. Prints its numbers
(docs/soft_fem_results.md, session 11).

The refined leg holds up to about 250 sim kPa (session 12), so its reductions are measured at a pressure
map scaled to ``--p-top`` (sim kPa of real 90 kPa, the default map times ``p_top / 343.5``):
``full`` runs the four test animations at full order (one file per animation in the cache, so they can
run as separate processes: ``--only NAME``), ``snapshots`` the default recipe's hypercube snapshot
designs and ``gait_snapshots`` the accurate preset's random gaits (``--only INDEX`` for one; once all
are there they are joined into the file ``build_reductions --refine 2 --p-max P [--preset accurate]``
reuses), ``accuracy`` compares a built reduction with the full
runs (relative RMS node error, 6-s crawl distance, CPU of the reduced runs against the full runs' own
CPU), ``speed`` times full and reduced order back to back in one process on the first ``--seconds`` of
each animation (the steps only, after three untimed ones), ``growth`` shows how the error builds up
over a long run (its error at shorter horizons, second by second, without rigid motion, the disk's
share; figure ``refined_error_growth_<seconds>s_<reduction>.png``), ``sensitivity`` the same for the
full model against itself with a parameter a hair away (``--stage full --perturb NAME`` first), and
``growth_figure`` puts recorded ones in one figure; ``slip`` sets each leg's sole slide, window by
window, beside full order's (where a sole slips in one model and holds in the other); ``projection``
compares the full runs with their projections onto a reduction's bases (the error floor of those bases),
``galerkin`` with runs on those bases with every element at weight 1 (no hyperreduction).
``build_variant`` builds an unregistered recipe with separate leg and disk tolerances from the cached
snapshots (hypercube, plus the first ``--gaits`` random gaits); the same ``--leg-mode-tol ...`` flags
select it in ``accuracy``, ``speed`` and ``growth``.
Results: ``bench/soft_fem/results/refined_mesh.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_reduction as br  # noqa: E402
import friction_solver  # noqa: E402
from coopt_soft_fem.fem.mesh import LegGeometry, pneunet_leg  # noqa: E402
from coopt_soft_fem.fem.model import FullModel  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel  # noqa: E402
from coopt_soft_fem.fem.robot import crawler_meshes, crawler_scene  # noqa: E402
from coopt_soft_fem.fem.scene import Part, Scene, SimParams  # noqa: E402
from coopt_soft_fem.reduction.build import (  # noqa: E402
    SNAPSHOT_DESIGNS,
    SNAPSHOT_PARAMS,
    build_preset,
    cache_dir,
    snapshot_rates,
    snapshot_tag,
)
from coopt_soft_fem.reduction.part import PartReduction  # noqa: E402
from coopt_soft_fem.reduction.pod import orthonormal_basis, pod_basis  # noqa: E402
from coopt_soft_fem.reduction.presets import PartRecipe, ReductionPreset, get_preset  # noqa: E402
from coopt_soft_fem.reduction.snapshots import animate, hypercube_schedule, random_gait_runs  # noqa: E402


def cost(steps: int) -> None:
    for refine in (1, 2):
        for name in ("six_legs_two_groups", "two_legs_90deg"):
            design, nreg, targets = br.animations(6.0)[name]
            scene = crawler_scene(design, LegGeometry(refine=refine), SimParams())
            scene.n_regulators = nreg
            nodes = sum(part.mesh.num_nodes for part in scene.parts)
            cpu = br._step_cpu(FullModel(scene), nreg, targets, steps * scene.params.dt)
            print(f"refine {refine}, {name}: {nodes} nodes, {cpu / steps * 1e3:.0f} ms CPU per full-order step",
                  flush=True)


REFINED = LegGeometry(refine=2)
RESULTS = Path(__file__).resolve().parent / "results" / "refined_mesh.json"


def _record(key: str, value, merge: bool = False) -> None:
    """Write ``value`` under ``key`` of the results file (``merge``: into the dict already there)."""
    report = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    report[key] = report.get(key, {}) | value if merge else value
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=2))


def _full_path(name: str, seconds: float, p_top: float, perturb: str | None = None) -> Path:
    suffix = (f"_{perturb}" if perturb else "") + friction_solver.tag()
    return cache_dir() / f"refined_full_{seconds:g}s{snapshot_tag(REFINED, p_top)}_{name}{suffix}.npz"


def _resumable_full_run(design, nreg: int, targets, seconds: float, rate: float, checkpoint: Path,
                        every: int = 5, checkpoint_every: int = 100, params: SimParams | None = None,
                        model_cls=FullModel) -> dict:
    """:func:`animate` at full order on the refined mesh, checkpointed every ``checkpoint_every`` steps
    to ``checkpoint`` (state, rate-limited pressures, recorded frames, CPU so far) and resumed from it,
    so that a run of hours survives the end of a session. Same steps and records as :func:`animate`
    (and the same ``model_cls``: a full-model constructor taking the scene)."""
    scene = crawler_scene(design, REFINED, params or SimParams())
    scene.n_regulators = nreg
    model = model_cls(scene)
    h, steps = scene.params.dt, int(round(seconds / scene.params.dt))
    start, p, pos, centre, cpu_before = 0, np.zeros(nreg), [], [], 0.0
    if checkpoint.exists():
        with np.load(checkpoint) as z:
            start, p, cpu_before = int(z["step"]), z["p"].copy(), float(z["cpu_s"])
            model.x, model.v, model.time = z["x"].copy(), z["v"].copy(), float(z["time"])
            pos, centre = list(z["positions"]), list(z["centre"])
        print(f"  resuming {checkpoint.name} at step {start} of {steps}", flush=True)
    c0 = time.process_time()
    for k in range(start, steps):
        p = p + np.clip(np.asarray(targets(k * h), dtype=float) - p, -rate * h, rate * h)
        if not model.step(p):
            break
        if (k + 1) % every == 0:
            pos.append(model.positions().copy())
            centre.append(model.centre(0))
        if (k + 1) % checkpoint_every == 0 and k + 1 < steps:
            tmp = checkpoint.with_suffix(".tmp.npz")
            np.savez(tmp, step=k + 1, p=p, x=model.x, v=model.v, time=model.time,
                     cpu_s=cpu_before + time.process_time() - c0, positions=np.asarray(pos), centre=np.asarray(centre))
            os.replace(tmp, checkpoint)
    return {"positions": np.asarray(pos), "centre": np.asarray(centre), "unstable": model.unstable,
            "reason": model.reason, "cpu_s": cpu_before + time.process_time() - c0}


def full(p_top: float, seconds: float, only: str | None, perturb: str | None = None) -> None:
    """Full-order test animations of the refined crawler at the scaled map (cached, one file each;
    checkpointed, so an interrupted run resumes where it stopped), with the parameters of
    :func:`bench_reduction.perturbed` ``(perturb)`` if given."""
    k = p_top / 343.5
    params, model_cls = br.perturbed(perturb) if perturb else (None, FullModel)
    for name, (design, nreg, targets) in br.animations(seconds, p_top).items():
        path = _full_path(name, seconds, p_top, perturb)
        if (only and name != only) or path.exists():
            continue
        res = _resumable_full_run(design, nreg, targets, seconds, k * br.RATE, path.with_suffix(".checkpoint.npz"),
                                  params=params, model_cls=model_cls)
        meta = {"cpu_s": res["cpu_s"], "unstable": bool(res["unstable"]), "reason": res["reason"]}
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, positions=res["positions"], centre=res["centre"], meta=np.array(json.dumps(meta)))
        path.with_suffix(".checkpoint.npz").unlink(missing_ok=True)
        print(f"full {name}: {meta}", flush=True)


def snapshots(p_top: float, only: int | None, gaits: int = 0) -> None:
    """Snapshots on the refined leg, one file per animation, joined once all are there: the default
    recipe's hypercube designs, or (``gaits`` > 0) the accurate recipe's ``gaits`` random crawling gaits."""
    hyper_rate, gait_rate = snapshot_rates(p_top)
    tag = snapshot_tag(REFINED, p_top)
    if gaits:
        name = f"snapshots_gaits_{gaits}{tag}"
        runs = [(design, n, targets, 6.0, gait_rate) for design, n, targets in random_gait_runs(gaits, p_top)]
    else:
        name = f"snapshots_default{tag}"
        runs = [(design, max(design), *hypercube_schedule(max(design), hold, p_top, hyper_rate), hyper_rate)
                for design, hold in SNAPSHOT_DESIGNS]
    parts = [cache_dir() / f"{name}_part{i}.npz" for i in range(len(runs))]
    for i, (design, n, targets, duration, rate) in enumerate(runs):
        if (only is not None and i != only) or parts[i].exists():
            continue
        c0 = time.process_time()
        out = animate(design, n, targets, duration, REFINED, SNAPSHOT_PARAMS, rate=rate, every=2)
        parts[i].parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(parts[i], leg=out["leg"], disk=out["disk"])
        print(f"snapshots of {design}: {len(out['disk'])} states, {time.process_time() - c0:.0f} s CPU"
              f"{' (UNSTABLE, truncated)' if out['unstable'] else ''}", flush=True)
    if all(p.exists() for p in parts):
        loaded = [np.load(p) for p in parts]
        joined = {k: np.concatenate([z[k] for z in loaded]) for k in ("leg", "disk")}
        np.savez_compressed(cache_dir() / f"{name}.npz", **joined)
        print(f"joined into {cache_dir() / f'{name}.npz'}: {len(joined['disk'])} disk states")


Recipe = str | ReductionPreset | None  # a preset's name, an ad hoc recipe (variant), or None: the tolerances


def variant(leg_mode_tol: float, disk_mode_tol: float, leg_hyper_tol: float, disk_hyper_tol: float,
            gaits: int = 0, ecsw_states: int = 120) -> ReductionPreset:
    """An unregistered recipe with separate leg and disk tolerances, from the hypercube snapshots and
    the first ``gaits`` random gaits' (its cache key holds its name and recipes, like a preset's)."""
    name = (f"variant_leg{leg_mode_tol:g}_{leg_hyper_tol:g}_disk{disk_mode_tol:g}_{disk_hyper_tol:g}"
            + (f"_gaits{gaits}" if gaits else "") + (f"_states{ecsw_states}" if ecsw_states != 120 else ""))
    return ReductionPreset(name, "bench/soft_fem/refined_mesh.py variant",
                           leg=PartRecipe(leg_mode_tol, leg_hyper_tol, ecsw_states),
                           disk=PartRecipe(disk_mode_tol, disk_hyper_tol, ecsw_states), gait_snapshots=gaits)


def _cached_snapshots(name: str, p_top: float, stage: str) -> dict:
    path = cache_dir() / f"{name}{snapshot_tag(REFINED, p_top)}.npz"
    if not path.exists():
        raise SystemExit(f"{path} is missing: run --stage {stage} --p-top {p_top:g} first")
    with np.load(path) as z:
        return {"leg": z["leg"], "disk": z["disk"]}


def build_variant(p_top: float, recipe: ReductionPreset) -> None:
    """Build an ad hoc recipe from the cached refined snapshots (``--stage snapshots`` and, for gaits,
    ``--stage gait_snapshots --gaits N``)."""
    gaits = recipe.gait_snapshots
    build_preset(recipe, REFINED, p_top, snapshots=_cached_snapshots("snapshots_default", p_top, "snapshots"),
                 gait_snapshots=_cached_snapshots(f"snapshots_gaits_{gaits}", p_top, f"gait_snapshots --gaits {gaits}")
                 if gaits else None)


def _reductions(p_top: float, mode_tol: float, hyper_tol: float, preset: Recipe):
    return br.cached_reductions(REFINED, mode_tol, hyper_tol, p_top, preset)


def _label(p_top: float, mode_tol: float, hyper_tol: float, preset: Recipe) -> str:
    name = preset if isinstance(preset, str) else preset.name if preset else None
    return f"p{p_top:g}_" + (name if name else f"{mode_tol:g}_{hyper_tol:g}") + friction_solver.tag()


def accuracy(p_top: float, seconds: float, mode_tol: float, hyper_tol: float, preset: Recipe) -> None:
    """A refined reduction against the cached full-order animations (those not run yet are skipped)."""
    red = br.run_reduced(seconds, mode_tol, hyper_tol, geom=REFINED, p_top=p_top, preset=preset)
    rows = {}
    for name in br.animations(seconds):
        ref = _load_full(name, seconds, p_top)
        if ref is None:
            continue
        met = br.metrics(ref, red[name])
        met.update(full_cpu_s=ref["cpu_s"], reduced_cpu_s=red[name]["cpu"],
                   cpu_ratio=ref["cpu_s"] / red[name]["cpu"],
                   full_unstable=ref["unstable"], reduced_unstable=bool(red[name]["unstable"]))
        rows[name] = met
        print(f"{name}: node error {met['rel_rms'] * 100:.2f}%, distance {met['distance_full_cm']:.3f} vs "
              f"{met['distance_reduced_cm']:.3f} cm, CPU {ref['cpu_s']:.0f} vs {red[name]['cpu']:.1f} s "
              f"({met['cpu_ratio']:.0f}x){' UNSTABLE' if met['reduced_unstable'] or met['full_unstable'] else ''}",
              flush=True)
    one = red[name]
    modes, elements = (one["modes"], one["disk_modes"]), (one["elements"], one["disk_elements"])
    print(f"leg / disk modes {modes}, elements {elements}")
    _record(f"accuracy_{seconds:g}s_{_label(p_top, mode_tol, hyper_tol, preset)}",
            {"animations": rows, "modes": modes, "elements": elements, "load": os.getloadavg()[0]})


REDUCED_REPEATS = 3  # reduced runs before and after the full one: this VM's speed drifts by 10-20% over minutes


def _animation_cpu(animation: tuple, *reductions) -> float:
    """CPU of the steps of ``animation = (design, regulators, targets, seconds, rate)`` on the refined
    mesh, full order or (given the leg and disk reductions) reduced."""
    design, nreg, targets, seconds, rate = animation
    scene = crawler_scene(design, REFINED, SimParams(), *reductions)
    scene.n_regulators = nreg
    model = (ReducedModel if reductions else FullModel)(scene)
    return br._step_cpu(model, nreg, targets, seconds, rate=rate, warmup=3)


def speed(p_top: float, seconds: float, mode_tol: float, hyper_tol: float, preset: Recipe,
          only: str | None = None, tag: str = "") -> None:
    """CPU of the steps, full vs reduced, in this process, first ``seconds`` of each animation (or of
    ``only``): the reduced model ``REDUCED_REPEATS`` times before and after one full-order run, its median
    taken; recorded under a key ending in ``_tag`` when given (another machine or code)."""
    leg, dsk = _reductions(p_top, mode_tol, hyper_tol, preset)
    rate, rows = p_top / 343.5 * br.RATE, {}
    for name, (design, nreg, targets) in br.animations(6.0, p_top).items():
        if only and name != only:
            continue
        animation = (design, nreg, targets, seconds, rate)
        reduced = [_animation_cpu(animation, leg, dsk) for _ in range(REDUCED_REPEATS)]
        full = _animation_cpu(animation)
        reduced += [_animation_cpu(animation, leg, dsk) for _ in range(REDUCED_REPEATS)]
        red = float(np.median(reduced))
        rows[name] = {"full_cpu_s": full, "reduced_cpu_s": red, "reduced_cpu_s_runs": reduced,
                      "speedup": full / red, "seconds": seconds, "load": os.getloadavg()[0]}
        print(f"{name}: full {full:.1f} s, reduced {red:.2f} s CPU (median; {min(reduced):.2f}-{max(reduced):.2f}) "
              f"for {seconds:g} s -> {full / red:.0f}x (load {os.getloadavg()[0]:.2f})", flush=True)
    _record(f"speed_{seconds:g}s_{_label(p_top, mode_tol, hyper_tol, preset)}{'_' + tag if tag else ''}", rows,
            merge=True)


GROWTH_HORIZONS = (1.0, 2.0, 4.0, 6.0, 10.0, 15.0, 20.0)


def _load_full(name: str, seconds: float, p_top: float, perturb: str | None = None,
               partial: bool = False) -> dict | None:
    """A cached full run, or (``partial``) the frames so far of one still running or stopped (its checkpoint)."""
    path = _full_path(name, seconds, p_top, perturb)
    checkpoint = path.with_suffix(".checkpoint.npz")
    if not path.exists() and partial and checkpoint.exists():
        with np.load(checkpoint) as z:
            print(f"{name}{' ' + perturb if perturb else ''}: the first {int(z['step']) * SimParams().dt:g} s "
                  f"of the {seconds:g}-s full run (its checkpoint)")
            return {"positions": z["positions"], "centre": z["centre"], "cpu_s": float(z["cpu_s"]), "partial": True}
    if not path.exists():
        print(f"{name}: no full-order run yet (--stage full --p-top {p_top:g} --seconds {seconds:g} --only {name}"
              + (f" --perturb {perturb}" if perturb else "") + ")")
        return None
    with np.load(path) as z:
        return {"positions": z["positions"], "centre": z["centre"]} | json.loads(str(z["meta"]))


def compare_over_time(name: str, ref: dict, other: dict, seconds: float) -> dict:
    """How ``other``'s frames drift from ``ref``'s (both ``{"positions", "centre"}``, ``seconds`` long):
    the criterion's relative RMS node error and crawl distance at shorter horizons (a prefix of a run is
    the shorter run for every animation but the Hamiltonian one, whose holds scale with its length),
    each 1-s window's RMS error (mm), the whole run's error without horizontal drift / rigid motion,
    and the disk's share of the squared error. Prints a line."""
    frame_dt = 5 * SimParams().dt
    n = min(len(ref["positions"]), len(other["positions"]))
    xf, xr = ref["positions"][:n], other["positions"][:n]
    seconds = min(seconds, round(n * frame_dt, 6))  # a partial run: up to its last frame
    horizons = {}
    for t in sorted({h for h in GROWTH_HORIZONS if h < seconds} | {seconds}):
        k = int(round(t / frame_dt))
        m = br.metrics({key: ref[key][:k] for key in ("positions", "centre")},
                       {key: other[key][:k] for key in ("positions", "centre")})
        horizons[f"{t:g}"] = {key: m[key] for key in ("rel_rms", "distance_full_cm", "distance_reduced_cm",
                                                      "distance_rel_err")}
    sq = np.sum((xf - xr) ** 2, axis=2)
    per_window = int(round(1.0 / frame_dt))
    disk_nodes = crawler_meshes(REFINED)[1].num_nodes
    row = {"horizons": horizons,
           "window_rms_mm": [float(np.sqrt(sq[i:i + per_window].mean())) for i in range(0, n - per_window + 1,
                                                                                       per_window)],
           "split": br.error_split(xf, xr), "disk_share_of_squared_error": float(sq[:, :disk_nodes].sum() / sq.sum())}
    print(f"{name}: node error by horizon " + ", ".join(f"{t} s {v['rel_rms'] * 100:.2f}%" for t, v in horizons.items())
          + f"; without rigid motion {row['split']['rel_rms_without_rigid_motion'] * 100:.2f}%, "
          f"disk share {row['disk_share_of_squared_error'] * 100:.0f}%, "
          f"distance error {horizons[f'{seconds:g}']['distance_rel_err'] * 100:.1f}%", flush=True)
    return row


def _record_growth(label: str, seconds: float, rows: dict, what: str) -> None:
    key = f"growth_{seconds:g}s_{label}"
    _record(key, rows, merge=True)
    plot_growth({what: json.loads(RESULTS.read_text())[key]}, f"refined mesh, {seconds:g}-s runs",
                RESULTS.parent / f"refined_error_growth_{seconds:g}s_{label}.png")


def growth(p_top: float, seconds: float, mode_tol: float, hyper_tol: float, preset: Recipe,
           only: str | None = None, partial: bool = False) -> None:
    """How a reduction's error builds up over the cached ``seconds``-long full runs
    (:func:`compare_over_time`). Figure: ``results/refined_error_growth_<seconds>s_<label>.png``."""
    red = br.run_reduced(seconds, mode_tol, hyper_tol, geom=REFINED, p_top=p_top, preset=preset, only=only)
    rows = {}
    for name in red:
        ref = _load_full(name, seconds, p_top, partial=partial)
        if ref is not None:
            rows[name] = compare_over_time(name, ref, red[name], seconds)
    label = _label(p_top, mode_tol, hyper_tol, preset)
    _record_growth(label, seconds, rows, label)


def sensitivity(p_top: float, seconds: float, perturb: str, only: str | None = None, partial: bool = False) -> None:
    """The full model against itself with :func:`bench_reduction.perturbed` ``(perturb)`` (both cached
    full runs, ``--stage full [--perturb NAME]``), compared as :func:`growth` compares a reduction: the
    error no reduced model can be expected to beat, horizon by horizon."""
    rows = {}
    for name in br.animations(seconds):
        if only and name != only:
            continue
        ref, other = (_load_full(name, seconds, p_top, partial=partial),
                      _load_full(name, seconds, p_top, perturb, partial=partial))
        if ref is not None and other is not None:
            rows[name] = compare_over_time(name, ref, other, seconds)
    _record_growth(f"p{p_top:g}_full_order_{perturb}", seconds, rows, f"full order against full order with {perturb}")


def part_displacements(model: ReducedModel, positions: np.ndarray) -> list[np.ndarray]:
    """Each part's displacements from rest in its own frame, ``(T, n_part, 3)``, of recorded world frames
    ``positions (T, N, 3)`` of the model's scene (the disk's nodes, then each leg's)."""
    out = []
    for i in range(len(model.scene.parts)):
        gi, g = model.where[i]
        grp = model.groups[gi]
        out.append((positions[:, model.offsets[i]:model.offsets[i + 1]] - grp.trans[g]) @ grp.rot[g] - grp.rest)
    return out


def projected_run(design, positions: np.ndarray, leg, disk) -> dict:
    """A recorded run's frames ``positions (T, N, 3)`` projected, part by part, onto the reductions' bases
    (least squares in each part's own frame): the frames closest to it that a reduced model on those bases
    can represent. Returns ``{"positions", "centre"}`` like a run (the centre: the disk nodes' mean)."""
    model = ReducedModel(crawler_scene(design, REFINED, SimParams(), leg_reduction=leg, disk_reduction=disk))
    out = np.empty_like(positions)
    for i, local in enumerate(part_displacements(model, positions)):
        gi, g = model.where[i]
        grp = model.groups[gi]
        phi = grp.phi.reshape(-1, grp.m)
        q = np.linalg.lstsq(phi, local.reshape(len(positions), -1).T, rcond=None)[0]
        out[:, model.offsets[i]:model.offsets[i + 1]] = ((grp.rest + (phi @ q).T.reshape(len(positions), -1, 3))
                                                          @ grp.rot[g].T + grp.trans[g])
    return {"positions": out, "centre": out[:, model.offsets[0]:model.offsets[1]].mean(axis=1)}


def projection(p_top: float, seconds: float, mode_tol: float, hyper_tol: float, preset: Recipe,
               only: str | None = None, partial: bool = False) -> None:
    """The error floor of a reduction's bases: the cached full runs projected onto them
    (:func:`projected_run`), compared with the full runs as :func:`growth` compares a reduced run."""
    leg, disk = _reductions(p_top, mode_tol, hyper_tol, preset)
    rows = {}
    for name, (design, _, _) in br.animations(seconds, p_top).items():
        ref = None if only and name != only else _load_full(name, seconds, p_top, partial=partial)
        if ref is not None:
            rows[name] = compare_over_time(name, ref, projected_run(design, ref["positions"], leg, disk), seconds)
    label = f"projection_{_label(p_top, mode_tol, hyper_tol, preset)}"
    _record_growth(label, seconds, rows, label)


def _all_elements(basis: np.ndarray, red: PartReduction, mesh) -> PartReduction:
    return PartReduction(basis, np.arange(mesh.num_tets), np.ones(mesh.num_tets), red.mesh_key,
                         {"kind": "all elements"})


def galerkin(p_top: float, seconds: float, mode_tol: float, hyper_tol: float, preset: Recipe,
             only: str | None = None, partial: bool = False, oracle_tol: float | None = None) -> None:
    """A reduction's bases with every element at weight 1 (no hyperreduction: the plain Galerkin model on
    those bases) run on the test animations and compared with the cached full runs as :func:`growth`
    compares the reduction itself: what the hyperreduction adds to the error, and what it does not.

    ``oracle_tol``: a diagnostic that trains on the test: each part's bases first gain the POD (at that
    tolerance) of the part's own shapes in the full run it is compared with, a basis no real reduction
    has. What the Galerkin model misses even then is not for snapshots or modes to fix.
    """
    reds, meshes = _reductions(p_top, mode_tol, hyper_tol, preset), crawler_meshes(REFINED)
    rows = {}
    for name, (design, nreg, targets) in br.animations(seconds, p_top).items():
        ref = None if only and name != only else _load_full(name, seconds, p_top, partial=partial)
        if ref is None:
            continue
        bases = [red.basis for red in reds]
        if oracle_tol is not None:
            model = ReducedModel(crawler_scene(design, REFINED, SimParams(), leg_reduction=reds[0],
                                               disk_reduction=reds[1]))
            shapes = part_displacements(model, ref["positions"])
            bases = [orthonormal_basis([reds[k].basis, pod_basis(np.concatenate(shapes[1:] if k == 0 else shapes[:1]),
                                                                 oracle_tol)[0]]) for k in (0, 1)]
            print(f"{name}: oracle bases {bases[0].shape[2]} leg / {bases[1].shape[2]} disk modes", flush=True)
        c0 = time.process_time()
        run = animate(design, nreg, targets, seconds, REFINED, SimParams(), rate=p_top / 343.5 * br.RATE, every=5,
                      model_cls=ReducedModel, leg_reduction=_all_elements(bases[0], reds[0], meshes[0]),
                      disk_reduction=_all_elements(bases[1], reds[1], meshes[1]))
        print(f"{name}: all-element Galerkin run {time.process_time() - c0:.0f} s CPU", flush=True)
        rows[name] = compare_over_time(name, ref, run, seconds)
    oracle = "" if oracle_tol is None else f"oracle{oracle_tol:g}_"
    label = f"{oracle}galerkin_{_label(p_top, mode_tol, hyper_tol, preset)}"
    _record_growth(label, seconds, rows, label)


def sole_slides(positions: np.ndarray, window_frames: int) -> np.ndarray:
    """How far each leg's sole slides over the floor, window by window: the mean horizontal displacement
    (mm) of the sole nodes that touch the floor at both ends of each window of ``window_frames`` frames
    (``positions (frames, nodes, 3)``: the disk's nodes, then each leg's), ``(windows, legs)``."""
    leg_mesh, disk_mesh = crawler_meshes(REFINED)
    sole = leg_mesh.node_sets["contact"]
    legs = (positions.shape[1] - disk_mesh.num_nodes) // leg_mesh.num_nodes
    floor = SimParams().contact.floor_z
    ends = positions[::window_frames]
    out = np.zeros((len(ends) - 1, legs))
    for k in range(legs):
        x = ends[:, disk_mesh.num_nodes + k * leg_mesh.num_nodes + sole]  # (windows + 1, sole, 3)
        for w in range(len(ends) - 1):
            down = (x[w, :, 2] < floor) & (x[w + 1, :, 2] < floor)
            if down.any():
                out[w, k] = float(np.linalg.norm(x[w + 1, down, :2] - x[w, down, :2], axis=1).mean())
    return out


def slip(p_top: float, seconds: float, mode_tol: float, hyper_tol: float, preset: Recipe, only: str | None,
         partial: bool = False, window_s: float = 0.5) -> None:
    """Where a reduction's trajectory parts from full order: each leg's sole slide per ``window_s``
    (:func:`sole_slides`), the disk's horizontal position and the RMS node error, side by side over the
    cached full run. Figure ``results/refined_slip_<seconds>s_<animation>.png``; rows in refined_mesh.json."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    red = br.run_reduced(seconds, mode_tol, hyper_tol, geom=REFINED, p_top=p_top, preset=preset, only=only)
    frame_dt = 5 * SimParams().dt
    per = int(round(window_s / frame_dt))
    for name, other in red.items():
        ref = _load_full(name, seconds, p_top, partial=partial)
        if ref is None:
            continue
        n = min(len(ref["positions"]), len(other["positions"]))
        xf, xr = ref["positions"][:n], other["positions"][:n]
        sf, sr = sole_slides(xf, per), sole_slides(xr, per)
        t = np.arange(n) * frame_dt
        err = np.sqrt(np.sum((xf - xr) ** 2, axis=2).mean(axis=1))
        row = {"window_s": window_s, "sole_slide_full_mm": sf.tolist(), "sole_slide_reduced_mm": sr.tolist(),
               "disk_x_full_mm": ref["centre"][:n, 0].tolist(), "disk_x_reduced_mm": other["centre"][:n, 0].tolist(),
               "rms_error_mm": err.tolist()}
        _record(f"slip_{seconds:g}s_{_label(p_top, mode_tol, hyper_tol, preset)}_{name}", row)
        worst = np.argsort(-np.abs(sf - sr).max(axis=1))[:5]
        print(f"{name}: windows ({window_s:g} s) where a sole slides most differently: "
              + "; ".join(f"{w * window_s:g}-{(w + 1) * window_s:g} s full {np.round(sf[w], 3)} reduced "
                          f"{np.round(sr[w], 3)} mm" for w in sorted(worst)), flush=True)
        fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
        axes[0].plot(t, ref["centre"][:n, 0], "k", label="full order")
        axes[0].plot(t, other["centre"][:n, 0], "C3--", label="reduced")
        axes[0].set_ylabel("disk x (mm)")
        axes[0].legend(loc="best")
        tw = (np.arange(len(sf)) + 0.5) * window_s
        for k in range(sf.shape[1]):
            axes[1].plot(tw, sf[:, k], f"C{k}-", label=f"leg {k + 1} full")
            axes[1].plot(tw, sr[:, k], f"C{k}--", label=f"leg {k + 1} reduced")
        axes[1].set_ylabel(f"sole slide per {window_s:g} s (mm)")
        axes[1].legend(loc="best", fontsize=7, ncol=2)
        axes[2].plot(t, err, "k")
        axes[2].set_ylabel("RMS node error (mm)")
        axes[2].set_xlabel("time (s)")
        fig.suptitle(f"{name}: reduced ({_label(p_top, mode_tol, hyper_tol, preset)}) vs full order, refined mesh")
        fig.tight_layout()
        fig.savefig(RESULTS.parent / f"refined_slip_{seconds:g}s_{name}.png", dpi=110)
        plt.close(fig)


def plot_growth(series: dict[str, dict], title: str, path: Path) -> None:
    """Error against horizon and second by second, one line per animation of each series
    (``{label: {animation: growth row}}``; the series solid, dashed, dotted, dash-dotted in turn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    colours = {name: f"C{i}" for i, name in enumerate(br.animations(6.0))}
    for j, (label, rows) in enumerate(series.items()):
        style = ("-", "--", ":", "-.")[j % 4]
        for name, row in rows.items():
            tag = name if len(series) == 1 else f"{name}: {label}"
            ts = [float(t) for t in row["horizons"]]
            ax1.plot(ts, [v["rel_rms"] * 100 for v in row["horizons"].values()], "o" + style, color=colours[name],
                     ms=3, label=tag)
            ax2.plot(np.arange(len(row["window_rms_mm"])) + 0.5, row["window_rms_mm"], style, color=colours[name],
                     label=tag)
    ax1.axhline(2.0, color="k", lw=0.8, ls=":")
    ax1.set(xlabel="horizon (s)", ylabel="relative RMS node error (%)", title="error over [0, horizon]")
    ax2.set(xlabel="time (s)", ylabel="RMS node error in the second (mm)", title="error, second by second")
    ax1.legend(fontsize=7)
    fig.suptitle(title if len(series) > 1 else f"{next(iter(series))}, {title}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")


def growth_figure(seconds: float, keys: list[str], name: str = "compared", labels: list[str] | None = None) -> None:
    """One figure of recorded growth results (keys as in refined_mesh.json after ``growth_<s>s_``; shown
    as ``labels`` if given), ``results/refined_error_growth_<seconds>s_<name>.png``."""
    report = json.loads(RESULTS.read_text())
    shown = labels if labels else keys
    if len(shown) != len(keys):
        raise SystemExit(f"--labels gives {len(shown)} names for {len(keys)} keys")
    plot_growth({label: report[f"growth_{seconds:g}s_{k}"] for label, k in zip(shown, keys)},
                f"refined mesh, {seconds:g}-s runs", RESULTS.parent / f"refined_error_growth_{seconds:g}s_{name}.png")


def ramp(seconds: float = 1.5, p_top: float = 343.5) -> None:
    """A clamped leg on each mesh, pressure ramped at the rate limit to ``p_top`` and held: tip
    deflection and the smallest element volume (relative to rest) along the way, or where it is flagged."""
    h = SimParams().dt
    for refine in (1, 2):
        leg = pneunet_leg(LegGeometry(refine=refine))
        lifted = leg.transformed(np.eye(3), (0.0, 0.0, 50.0))
        model = FullModel(Scene([Part(lifted, regulator=0, fixed=leg.node_sets["root"])], params=SimParams()))
        tip, p, c0 = leg.node_sets["tip"], 0.0, time.process_time()
        vol0 = model._signed_volumes(model.x)
        for k in range(int(round(seconds / h))):
            p = min(p_top, p + br.RATE * h)
            if not model.step(np.array([p])):
                print(f"refine {refine}: flagged at t = {model.time:.2f} s, p = {p:.1f}: {model.reason}")
                break
            if k % 15 == 0 or k == int(round(seconds / h)) - 1:
                dz = model.x[tip, 2].mean() - lifted.nodes[tip, 2].mean()
                vol = float(np.min(model._signed_volumes(model.x) / vol0))
                print(f"refine {refine}: t = {(k + 1) * h:.2f} s, p = {p:6.1f} sim kPa, tip dz = {dz:7.2f} mm, "
                      f"smallest element volume {vol:.3f} of rest", flush=True)
        print(f"refine {refine}: {time.process_time() - c0:.1f} s CPU")


def rig() -> None:
    from coopt_soft_fem.calibrate import BendingRig

    from coopt_core.errors import ConfigError

    for refine in (1, 2):
        try:
            _, angles = BendingRig(LegGeometry(refine=refine), p_hi=343.5, levels=12, settle=0.4).curve()
            print(f"refine {refine}: bend {np.round(angles, 1)} deg at 0-343.5 sim kPa", flush=True)
        except ConfigError as err:
            print(f"refine {refine}: {err}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    stages = ("cost", "ramp", "rig", "full", "snapshots", "gait_snapshots", "accuracy", "speed", "growth",
              "sensitivity", "growth_figure", "build_variant", "slip", "projection", "galerkin")
    ap.add_argument("--stage", choices=stages, required=True)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--p-top", type=float, default=None, help="sim kPa of real 90 kPa (ramp: 343.5; others: 240)")
    ap.add_argument("--seconds", type=float, default=None, help="simulated s (ramp 1.5, full 6, speed 1)")
    ap.add_argument("--only", default=None, help="full/speed/growth: one animation; snapshots: one design index")
    ap.add_argument("--mode-tol", type=float, default=0.0032)
    ap.add_argument("--hyper-tol", type=float, default=0.001)
    ap.add_argument("--preset", default=None, help="accuracy/speed: a reduction preset instead of the tolerances")
    ap.add_argument("--leg-mode-tol", type=float, default=None,
                    help="a variant: separate leg / disk tolerances (the others default to --mode-tol / --hyper-tol)")
    ap.add_argument("--disk-mode-tol", type=float, default=None)
    ap.add_argument("--leg-hyper-tol", type=float, default=None)
    ap.add_argument("--disk-hyper-tol", type=float, default=None)
    ap.add_argument("--gaits", type=int, default=None,
                    help="gait_snapshots: how many of the random gaits (default: the accurate preset's 10); a "
                         "variant: its hypercube snapshots plus these gaits' (default none)")
    ap.add_argument("--perturb", default=None, choices=tuple(br.PERTURBATIONS) + tuple(br.MATERIAL_PERTURBATIONS),
                    help="full: run with these parameters; sensitivity: compare such a run with the unperturbed one")
    ap.add_argument("--partial", action="store_true",
                    help="growth/sensitivity: also full runs not finished yet (their checkpoints' frames)")
    ap.add_argument("--tag", default="", help="speed: suffix of the recorded key (e.g. the session or machine); "
                    "growth_figure: the figure's name (default compared)")
    ap.add_argument("--oracle-tol", type=float, default=None,
                    help="galerkin: add the POD of the compared full run's own shapes (a diagnostic)")
    ap.add_argument("--keys", default="", help="growth_figure: recorded growth labels, comma-separated")
    ap.add_argument("--labels", default="", help="growth_figure: their names in the legend, comma-separated")
    ap.add_argument("--ecsw-states", type=int, default=120, help="a variant: ECSW training states of each part")
    a = ap.parse_args()
    parts = (a.leg_mode_tol, a.disk_mode_tol, a.leg_hyper_tol, a.disk_hyper_tol)
    recipe: Recipe = a.preset
    if any(v is not None for v in parts) or a.stage == "build_variant":
        recipe = variant(*(v if v is not None else d for v, d in zip(parts, (a.mode_tol, a.mode_tol, a.hyper_tol,
                                                                             a.hyper_tol))),
                         gaits=a.gaits or 0, ecsw_states=a.ecsw_states)
    p_top = a.p_top if a.p_top is not None else (343.5 if a.stage == "ramp" else 240.0)
    run = {
        "cost": lambda: cost(a.steps),
        "ramp": lambda: ramp(a.seconds or 1.5, p_top),
        "rig": rig,
        "full": lambda: full(p_top, a.seconds or 6.0, a.only, a.perturb),
        "snapshots": lambda: snapshots(p_top, None if a.only is None else int(a.only)),
        "gait_snapshots": lambda: snapshots(p_top, None if a.only is None else int(a.only),
                                            a.gaits or get_preset("accurate").gait_snapshots),
        "accuracy": lambda: accuracy(p_top, a.seconds or 6.0, a.mode_tol, a.hyper_tol, recipe),
        "speed": lambda: speed(p_top, a.seconds or 1.0, a.mode_tol, a.hyper_tol, recipe, a.only, a.tag),
        "growth": lambda: growth(p_top, a.seconds or 20.0, a.mode_tol, a.hyper_tol, recipe, a.only, a.partial),
        "sensitivity": lambda: sensitivity(p_top, a.seconds or 20.0, a.perturb or "friction_1e-3", a.only, a.partial),
        "growth_figure": lambda: growth_figure(a.seconds or 20.0, a.keys.split(","), a.tag or "compared",
                                               [v for v in a.labels.split(",") if v]),
        "build_variant": lambda: build_variant(p_top, recipe),
        "slip": lambda: slip(p_top, a.seconds or 20.0, a.mode_tol, a.hyper_tol, recipe, a.only, a.partial),
        "projection": lambda: projection(p_top, a.seconds or 20.0, a.mode_tol, a.hyper_tol, recipe, a.only, a.partial),
        "galerkin": lambda: galerkin(p_top, a.seconds or 20.0, a.mode_tol, a.hyper_tol, recipe, a.only, a.partial,
                                     a.oracle_tol),
    }
    run[a.stage]()


if __name__ == "__main__":
    main()
