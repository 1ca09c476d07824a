"""Build (or load from the cache) the modular reduction of the crawler: one leg, one disk.

The cache lives in ``$COOPT_SOFT_FEM_CACHE`` (default ``~/.cache/coopt_soft_fem``), falling back
to reductions shipped inside the package; files are keyed by mesh hash, tolerances and the
snapshot recipe. Build from the command line with ``python -m coopt_soft_fem.build_reductions``.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from coopt_core.errors import ConfigError
from coopt_soft_fem.env import PressureMap
from coopt_soft_fem.fem.contact import ContactParams
from coopt_soft_fem.fem.mesh import DEFAULT_LEG, LegGeometry, check_pressure_top
from coopt_soft_fem.fem.robot import crawler_meshes
from coopt_soft_fem.fem.scene import SimParams
from coopt_soft_fem.reduction.ecsw import ecsw
from coopt_soft_fem.reduction.part import PartReduction
from coopt_soft_fem.reduction.pod import orthonormal_basis, pod_basis, rigid_planar_modes
from coopt_soft_fem.reduction.presets import ReductionPreset
from coopt_soft_fem.reduction.snapshots import animate, hypercube_schedule, random_gait_runs

RECIPE_VERSION = 1
# The snapshot runs' physics: that of every shipped reduction (recipe 1), whose snapshots were taken with
# the schedule friction solve, the default before Newton; pinned so a rebuild reproduces the shipped
# files under their keys. The reductions are measured against Newton full-order runs
# (docs/soft_fem_results.md), and a new recipe version would be the place to change it.
SNAPSHOT_PARAMS = SimParams(contact=ContactParams(solver="schedule"))
PACKAGED = Path(__file__).resolve().parent.parent / "data" / "reductions"

# Snapshot designs (slot entries = independent regulator index + 1) and hypercube hold times.
SNAPSHOT_DESIGNS: list[tuple[tuple[int, ...], float]] = [
    ((1, 0, 0, 2, 0, 3, 0, 0), 0.5),
    ((0, 1, 0, 2, 0, 3, 0, 4), 0.35),
    ((1, 2, 0, 3, 4, 0, 5, 6), 0.15),
]


# The hypercube snapshots' slew rate (simulator kPa/s) at the default pressure map's top, 343.5 sim kPa;
# other tops scale it (a map proportional to the default one keeps the same time course).
DEFAULT_P_MAX = 343.5
HYPERCUBE_RATE = 600.0


def snapshot_rates(p_max: float) -> tuple[float, float]:
    """``(hypercube, gait)`` slew rates (simulator kPa/s) of the snapshot animations for a map whose
    real 90 kPa is ``p_max`` sim kPa: the default recipe's 600 kPa/s and the regulators' real 150 kPa/s
    through the default map, both scaled by ``p_max / 343.5``."""
    k = p_max / DEFAULT_P_MAX
    return HYPERCUBE_RATE * k, 150.0 * PressureMap().slope * k


def snapshot_tag(geom: LegGeometry, p_max: float) -> str:
    """Suffix of the snapshot cache files: ``_r<refine>`` for a refined leg, ``_p<p_max>`` for a
    pressure top other than 343.5 (the default mesh at the default map has none)."""
    return ("" if geom.refine == 1 else f"_r{geom.refine}") + ("" if p_max == DEFAULT_P_MAX else f"_p{p_max:g}")


def cache_dir() -> Path:
    """Where reductions are written."""
    return Path(os.environ.get("COOPT_SOFT_FEM_CACHE", Path.home() / ".cache" / "coopt_soft_fem"))


def reduction_key(geom: LegGeometry, mode_tol: float, hyper_tol: float, p_max: float,
                  preset: ReductionPreset | None = None) -> str:
    """Cache key: mesh hashes, tolerances (or the preset's recipe), snapshot recipe, and the top
    pressure (rounded to 1e-6 kPa: the simulator computes it from its pressure map in floating point)."""
    leg, dsk = crawler_meshes(geom)
    recipe: dict = {"mode_tol": mode_tol, "hyper_tol": hyper_tol}
    if preset is not None:  # the recipe, not its description
        recipe = {"preset": preset.name, "leg_recipe": asdict(preset.leg), "disk_recipe": asdict(preset.disk),
                  "gait_snapshots": preset.gait_snapshots}
    blob = json.dumps({"leg": leg.key(), "disk": dsk.key(), **recipe,
                       "p_max": round(float(p_max), 6), "recipe": RECIPE_VERSION, "designs": SNAPSHOT_DESIGNS})
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def collect_snapshots(geom: LegGeometry, p_max: float, rate: float, params: SimParams | None = None,
                      designs=None, every: int = 2, log=print, **scene_kw) -> dict[str, np.ndarray]:
    """Full-order hypercube animations of the snapshot designs; leg snapshots in the slot-0 frame.

    ``scene_kw`` go to :func:`~coopt_soft_fem.fem.robot.crawler_scene` (e.g. ``tie``).
    """
    legs, disks = [], []
    for design, hold in designs or SNAPSHOT_DESIGNS:
        n = max(design)
        targets, duration = hypercube_schedule(n, hold, p_max, rate)
        t0 = time.time()
        out = animate(design, n, targets, duration, geom, params or SNAPSHOT_PARAMS, rate=rate, every=every,
                      **scene_kw)
        log(f"  snapshots of {design}: {len(out['disk'])} states, {duration:.1f} s simulated in "
            f"{time.time() - t0:.0f} s{' (UNSTABLE, truncated)' if out['unstable'] else ''}")
        legs.append(out["leg"])
        disks.append(out["disk"])
    return {"leg": np.concatenate(legs), "disk": np.concatenate(disks)}


def collect_gait_snapshots(geom: LegGeometry, p_on: float, count: int, rate: float | None = None,
                           seconds: float = 6.0, params: SimParams | None = None, every: int = 2,
                           log=print) -> dict[str, np.ndarray]:
    """Full-order snapshots of ``count`` random crawling gaits
    (:func:`~coopt_soft_fem.reduction.snapshots.random_gait_runs`), ``seconds`` each, with the
    regulators' slew ``rate`` (simulator kPa/s; default: :func:`snapshot_rates` of ``p_on``, the real
    150 kPa/s through the default pressure map at ``p_on`` 343.5); leg snapshots in the slot-0 frame."""
    rate = snapshot_rates(p_on)[1] if rate is None else rate
    legs, disks = [], []
    for design, n, targets in random_gait_runs(count, p_on):
        t0 = time.process_time()
        out = animate(design, n, targets, seconds, geom, params or SNAPSHOT_PARAMS, rate=rate, every=every)
        log(f"  gait snapshots of {design}: {len(out['disk'])} states, {time.process_time() - t0:.0f} s CPU"
            f"{' (UNSTABLE, truncated)' if out['unstable'] else ''}")
        legs.append(out["leg"])
        disks.append(out["disk"])
    return {"leg": np.concatenate(legs), "disk": np.concatenate(disks)}


def reduce_part(mesh, snapshots: np.ndarray, mode_tol: float, hyper_tol: float,
                ecsw_states: int = 120) -> PartReduction:
    """POD (plus planar rigid modes) and ECSW of one part from its snapshots.

    ECSW trains on ``ecsw_states`` evenly spaced snapshots; ``ecsw_states=0`` skips it and keeps
    every element at weight 1.

    The planar rigid modes (translations, yaw about the disk axis) are always in the basis, so they
    are projected out of the snapshot displacements before the SVD; otherwise the robot's travel
    dominates the singular-value energy and the tolerance discards the deformation modes.
    """
    t0 = time.time()
    rigid = orthonormal_basis([rigid_planar_modes(mesh.nodes)])
    flat = rigid.reshape(-1, rigid.shape[2])
    disp = (snapshots - mesh.nodes[None]).reshape(len(snapshots), -1)
    disp = disp - (disp @ flat) @ flat.T
    pod, sv = pod_basis(disp.reshape(snapshots.shape), mode_tol)
    basis = orthonormal_basis([rigid, pod])
    if ecsw_states:
        elements, weights, res = ecsw(mesh, basis, snapshots, hyper_tol, max_snapshots=ecsw_states)
    else:
        elements, weights, res = np.arange(mesh.num_tets), np.ones(mesh.num_tets), 0.0
    info = {"mode_tol": mode_tol, "hyper_tol": hyper_tol, "ecsw_states": ecsw_states, "pod_modes": int(pod.shape[2]),
            "modes": int(basis.shape[2]), "elements": int(len(elements)), "total_elements": int(mesh.num_tets),
            "ecsw_residual": res, "snapshots": int(len(snapshots)), "singular_values": sv[:60].tolist(),
            "build_seconds": time.time() - t0}
    return PartReduction(basis, elements, weights, mesh.key(), info)


def build_reductions(geom: LegGeometry = DEFAULT_LEG, mode_tol: float = 0.0032, hyper_tol: float = 0.001,
                     p_max: float = DEFAULT_P_MAX, rate: float | None = None, snapshots: dict | None = None,
                     log=print) -> tuple[PartReduction, PartReduction]:
    """Build the leg and disk reductions and write them to the cache (hypercube snapshots at ``rate``,
    default :func:`snapshot_rates`, unless ``snapshots`` are given)."""
    leg, dsk = crawler_meshes(geom)
    snaps = snapshots or collect_snapshots(geom, p_max, snapshot_rates(p_max)[0] if rate is None else rate, log=log)
    red_leg = reduce_part(leg, snaps["leg"], mode_tol, hyper_tol)
    red_disk = reduce_part(dsk, snaps["disk"], mode_tol, hyper_tol)
    key = reduction_key(geom, mode_tol, hyper_tol, p_max)
    for name, red in (("leg", red_leg), ("disk", red_disk)):
        red.info["geometry"] = asdict(geom)
        red.save(cache_dir() / f"{key}_{name}.npz")
    log(f"  leg: {red_leg.info['modes']} modes, {red_leg.info['elements']}/{leg.num_tets} elements; "
        f"disk: {red_disk.info['modes']} modes, {red_disk.info['elements']}/{dsk.num_tets} elements -> {cache_dir()}")
    return red_leg, red_disk


def build_preset(preset: ReductionPreset, geom: LegGeometry = DEFAULT_LEG, p_max: float = DEFAULT_P_MAX,
                 snapshots: dict | None = None, gait_snapshots: dict | None = None,
                 log=print) -> tuple[PartReduction, PartReduction]:
    """Build the leg and disk reductions of a preset and write them to the cache.

    Args:
        preset: The recipe.
        geom: Leg geometry.
        p_max: Simulated pressure of the "on" state (kPa).
        snapshots: The hypercube snapshots (:func:`collect_snapshots`; collected if None).
        gait_snapshots: The preset's gait snapshots (:func:`collect_gait_snapshots`; collected if None
            and the preset has any).
    """
    leg, dsk = crawler_meshes(geom)
    snaps = snapshots or collect_snapshots(geom, p_max, snapshot_rates(p_max)[0], log=log)
    if preset.gait_snapshots:
        gaits = gait_snapshots or collect_gait_snapshots(geom, p_max, preset.gait_snapshots, log=log)
        snaps = {k: np.concatenate([snaps[k], gaits[k]]) for k in ("leg", "disk")}
    reds = [reduce_part(mesh, snaps[name], part.mode_tol, part.hyper_tol, part.ecsw_states)
            for mesh, name, part in ((leg, "leg", preset.leg), (dsk, "disk", preset.disk))]
    key = reduction_key(geom, 0.0, 0.0, p_max, preset)
    for name, red in zip(("leg", "disk"), reds):
        red.info.update(geometry=asdict(geom), preset=preset.name)
        red.save(cache_dir() / f"{key}_{name}.npz")
    log(f"  preset {preset.name}: leg {reds[0].info['modes']} modes, {reds[0].info['elements']}/{leg.num_tets} "
        f"elements; disk {reds[1].info['modes']} modes, {reds[1].info['elements']}/{dsk.num_tets} elements "
        f"-> {cache_dir()}")
    return reds[0], reds[1]


def load_reductions(geom: LegGeometry = DEFAULT_LEG, mode_tol: float = 0.0032, hyper_tol: float = 0.001,
                    p_max: float = DEFAULT_P_MAX,
                    preset: ReductionPreset | None = None) -> tuple[PartReduction, PartReduction]:
    """Load cached (or packaged) leg and disk reductions (of ``preset`` if given, else of the tolerances).

    Raises:
        ConfigError: If none was built for these meshes and tolerances, with the command that builds it,
            or if the leg is known not to hold ``p_max``.
    """
    check_pressure_top(geom, p_max, f"p_max {p_max:g}")
    key = reduction_key(geom, 0.0, 0.0, p_max, preset) if preset else reduction_key(geom, mode_tol, hyper_tol, p_max)
    for folder in (cache_dir(), PACKAGED):
        paths = [folder / f"{key}_{n}.npz" for n in ("leg", "disk")]
        if all(p.exists() for p in paths):
            leg, dsk = crawler_meshes(geom)
            red = [PartReduction.load(p) for p in paths]
            red[0].check_mesh(leg)
            red[1].check_mesh(dsk)
            return red[0], red[1]
    missing = " and ".join(str(cache_dir() / f"{key}_{n}.npz") for n in ("leg", "disk")
                           if not (cache_dir() / f"{key}_{n}.npz").exists())
    flags = ((f" --refine {geom.refine}" if geom.refine != 1 else "")
             + (f" --p-max {p_max:g}" if p_max != DEFAULT_P_MAX else ""))
    # measured: refine=2 snapshots 2,153 CPU-s on a Zen-5 VM, 5,167 on an older EPYC VM; each reduction 215-245 s
    gaits = preset.gait_snapshots if preset is not None else 0
    cost = ("about 35-90 CPU-minutes of full-order snapshots for a refine=2 mesh, once, cached and reused; then "
            "about 4 CPU-minutes per reduction" if geom.refine != 1 and not gaits else
            "full-order snapshots of hours for a refined mesh" if geom.refine != 1 else
            f"about {10 + 3 * gaits} CPU-minutes of full-order snapshots, once")
    other = ("" if replace(geom, refine=1) == DEFAULT_LEG else " (the command builds the default leg, refined or "
             "not; for this geometry call coopt_soft_fem.reduction.build.build_reductions(geom, ...) from Python)")
    what = (f"the '{preset.name}' reduction" if preset is not None
            else f"the reduction with mode_tol={mode_tol}, hyper_tol={hyper_tol}")
    command = (f"python -m coopt_soft_fem.build_reductions --preset {preset.name}{flags}" if preset is not None
               else f"python -m coopt_soft_fem.build_reductions --mode-tol {mode_tol} --hyper-tol {hyper_tol}{flags}")
    fallback = "sim.preset=null or sim.mode=full" if preset is not None else "sim.mode=full"
    raise ConfigError(
        f"Missing reduction file {missing}: {what} of this crawler (p_max {p_max:g}, leg geometry {geom}) is "
        f"not in the cache {cache_dir()} nor shipped in {PACKAGED}, which holds reductions of the default leg mesh "
        f"only. Build it once with '{command}'{other} ({cost}), or use {fallback}."
    )
