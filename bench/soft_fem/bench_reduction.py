"""Reduced against full order on the thesis's four test animations, on the default or the refined leg mesh.

Usage:
    python bench/soft_fem/bench_reduction.py --stage STAGE [--seconds S] [--only NAME]
        [--mode-tol M --hyper-tol E | --preset NAME] [--refine 2 --p-top 240] [--perturb NAME]

Stages:
    full      full-order runs of the animations (the reference; cached in ``$COOPT_SOFT_FEM_CACHE``, one file
              per animation, checkpointed every 100 steps so that a run of hours resumes where it stopped;
              ``--only NAME`` runs one, so that several processes share the work; ``--perturb NAME`` runs a
              full model with a parameter changed, for ``diagnose.py sensitivity``)
    accuracy  a cached reduction against those runs: relative RMS node error and crawl distance over
              [0, t] for t = 1, 2, 4, 6, 10, 15, 20 s up to ``--seconds``, the error without rigid motion,
              and the CPU of both; figure ``results/accuracy_<S>s_<mesh>_<reduction>_<solver>.png``
    speed     CPU time of the steps only, full and reduced order back to back in one process on the first
              ``--seconds`` of each animation (three untimed warm-up steps; the reduced model three times
              before and three times after the full one, median)
    episode   CPU time of a 20-s episode of the 6-leg reduced crawler ``(1,2,3,0,1,2,3,0)`` under random
              pressures through ``CrawlerEnv`` (3 repeats, ``tangent_every`` 1 and 4; default reduction)
    profile   where that episode's time goes (cProfile, own time per function)
    grid      the 3 x 3 tolerance grid of the thesis's figure 5.8 on the default mesh: mean node error
              against the reduced CPU time, ``results/fig58.png`` (builds the grid's reductions from one
              set of snapshots: ``python -m coopt_soft_fem.build_reductions --grid`` first)

The reduction is the one of ``--mode-tol`` / ``--hyper-tol`` (default the thesis's 0.0032 / 0.001) or of
``--preset``; the refined mesh (``--refine 2``) needs ``--p-top 240``, the pressure map scaled to real
90 kPa = 240 sim kPa, and a reduction built for it (``python -m coopt_soft_fem.build_reductions --refine 2
--p-max 240 --mode-tol M --hyper-tol E``). Every model uses the library's friction solver (Newton) unless
``COOPT_BENCH_FRICTION_SOLVER=schedule`` (:mod:`friction_solver`).

Results are appended to ``bench/soft_fem/results/reduction.json`` under ``<stage>_<S>s/<mesh>/<reduction>/
<solver>``, each run with its machine (CPU model, cores) and date.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))
import friction_solver  # noqa: E402
import numpy as np  # noqa: E402
from coopt_soft_fem.env import PressureMap  # noqa: E402
from coopt_soft_fem.fem.mesh import DEFAULT_LEG, LegGeometry  # noqa: E402
from coopt_soft_fem.fem.model import FullModel  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel  # noqa: E402
from coopt_soft_fem.fem.robot import crawler_meshes, crawler_scene  # noqa: E402
from coopt_soft_fem.fem.scene import Scene, SimParams  # noqa: E402
from coopt_soft_fem.reduction.build import cache_dir, load_reductions, snapshot_tag  # noqa: E402
from coopt_soft_fem.reduction.presets import get_preset  # noqa: E402
from coopt_soft_fem.reduction.snapshots import TEST_ANIMATION_DESIGNS, animate, gray_code  # noqa: E402

friction_solver.apply()  # COOPT_BENCH_FRICTION_SOLVER, for every model any benchmark builds

OUT = Path(__file__).resolve().parent / "results"
PMAP = PressureMap()
DEFAULT_P_TOP = 343.5  # simulated kPa of real 90 kPa in the default pressure map
RATE = 150.0 * PMAP.slope  # the regulators' 150 kPa/s in simulator kPa/s, at the default map
FWD = np.array([np.cos(np.radians(22.5)), np.sin(np.radians(22.5))])
HORIZONS = (1.0, 2.0, 4.0, 6.0, 10.0, 15.0, 20.0)
FRAME_EVERY = 5  # steps between recorded frames

PERTURBATIONS = {  # name: full-order parameters a hair away from the defaults
    "gravity_1e-6": lambda: dataclasses.replace(SimParams(), gravity=(0.0, 0.0, -9800.0 * (1 + 1e-6))),
    "friction_1e-3": lambda: dataclasses.replace(SimParams(), contact=dataclasses.replace(
        SimParams().contact, friction=SimParams().contact.friction * (1 + 1e-3))),
}
# name: relative change of every Young's modulus of the full model, of the size of a material's calibration
# error: how far the full model's own trajectories move under it puts a node-error target in scale.
MATERIAL_PERTURBATIONS = {"young_1e-2": 1e-2, "young_1e-3": 1e-3}


# --- what was run, where -------------------------------------------------------------------------------

def machine() -> str:
    """The CPU model, family / model numbers and core count of this machine."""
    info: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            info.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    name = info.get("model name", platform.processor() or platform.machine())
    family = f" (family {info['cpu family']}, model {info['model']})" if "cpu family" in info else ""
    return f"{name}{family}, {os.cpu_count()} cores"


def record(path: Path, key: str, result: dict, what: str) -> None:
    """Append one run's ``result`` under ``key`` of the JSON file ``path`` (re-read first: stages may run side
    by side), with this machine, the date and the friction solver."""
    report = json.loads(path.read_text()) if path.exists() else {}
    entry = report.setdefault(key, {"what": what, "runs": []})
    entry["what"] = what
    entry["runs"].append({"machine": machine(), "date": datetime.date.today().isoformat(),
                          "friction_solver": friction_solver.solver(), "result": result})
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1))


def mesh_label(geom: LegGeometry, p_top: float) -> str:
    return "default" if geom.refine == 1 and p_top == DEFAULT_P_TOP else f"refine{geom.refine}_p{p_top:g}"


def reduction_label(mode_tol: float, hyper_tol: float, preset: str | None) -> str:
    return preset if preset else f"{mode_tol:g}_{hyper_tol:g}"


def result_key(stage: str, seconds: float, geom: LegGeometry, p_top: float, reduction: str) -> str:
    return f"{stage}_{seconds:g}s/{mesh_label(geom, p_top)}/{reduction}/{friction_solver.solver()}"


# --- the test animations ---------------------------------------------------------------------------------

def animations(seconds: float, p_top: float = DEFAULT_P_TOP) -> dict:
    """The four test animations of the thesis: ``{name: (design, regulators, targets(t) in sim kPa)}``.

    ``p_top`` is the simulated pressure of real 90 kPa: the targets are the default map's scaled by
    ``p_top / 343.5`` (rate-limit them at :func:`rate` ``(p_top)``). The hamiltonian animation's holds
    scale with ``seconds``; the others are periodic, so their first seconds are the shorter run."""
    k = p_top / DEFAULT_P_TOP
    if k != 1.0:
        return {name: (d, n, lambda t, f=f: k * np.asarray(f(t))) for name, (d, n, f) in animations(seconds).items()}
    hi = float(PMAP(np.array([90.0]))[0])
    verts = gray_code(4)
    hold = seconds / len(verts)

    def hamiltonian(t):
        return verts[min(int(t / hold), 15)] * hi

    def baseline(t):
        w = 2 * np.pi * t / 4.0
        return PMAP(np.array([45 + 45 * np.sin(w), 45 + 45 * np.sin(w - np.radians(110)), 0.0]))

    def alternate(t):
        on = int(t / 1.0) % 2 == 0
        return np.array([hi if on else 0.0, 0.0 if on else hi, 0.0])

    d = TEST_ANIMATION_DESIGNS
    return {"hamiltonian": (d["hamiltonian"], 4, hamiltonian), "baseline_gait": (d["baseline_gait"], 3, baseline),
            "two_legs_90deg": (d["two_legs_90deg"], 3, alternate),
            "six_legs_two_groups": (d["six_legs_two_groups"], 3, alternate)}


def rate(p_top: float = DEFAULT_P_TOP) -> float:
    """The regulators' slew rate (sim kPa/s) at a map whose real 90 kPa is ``p_top``."""
    return RATE * p_top / DEFAULT_P_TOP


# --- comparing runs --------------------------------------------------------------------------------------

def metrics(full: dict, red: dict) -> dict:
    """Relative RMS node error (over all nodes and recorded frames, relative to the full run's RMS motion)
    and forward crawl distance of the disk centre (cm) of run ``red`` against run ``full``."""
    n = min(len(full["positions"]), len(red["positions"]))
    xf, xr = full["positions"][:n], red["positions"][:n]
    err = np.linalg.norm(xf - xr, axis=2)
    disp_rms = float(np.sqrt(np.mean(np.sum((xf - full["positions"][0][None]) ** 2, axis=2))))
    dist_f = float((full["centre"][n - 1, :2] - full["centre"][0, :2]) @ FWD) / 10.0
    dist_r = float((red["centre"][n - 1, :2] - red["centre"][0, :2]) @ FWD) / 10.0
    return {"mean_l2_mm": float(err.mean()), "rms_mm": float(np.sqrt(np.mean(err**2))),
            "rel_rms": float(np.sqrt(np.mean(err**2)) / max(disp_rms, 1e-12)), "motion_rms_mm": disp_rms,
            "distance_full_cm": dist_f, "distance_reduced_cm": dist_r,
            "distance_rel_err": abs(dist_r - dist_f) / max(abs(dist_f), 1e-9)}


def rigid_residual(xf: np.ndarray, xr: np.ndarray) -> np.ndarray:
    """Squared node distances ``(T, N)`` left after the best rigid motion of each frame of ``xr`` onto ``xf``."""
    out = np.empty(xf.shape[:2])
    for t, (a, b) in enumerate(zip(xf, xr)):
        ca, cb = a.mean(0), b.mean(0)
        u, _, vt = np.linalg.svd((b - cb).T @ (a - ca))
        d = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
        out[t] = np.sum((a - ca - (b - cb) @ (vt.T @ d @ u.T).T) ** 2, axis=1)
    return out


def error_split(xf: np.ndarray, xr: np.ndarray) -> dict:
    """Relative RMS node error of frames ``xr`` against ``xf`` (both ``(T, N, 3)``): all of it, without the
    whole robot's mean horizontal offset, and without each frame's best rigid motion (what is left is shape)."""
    disp = float(np.sqrt(np.mean(np.sum((xf - xf[0][None]) ** 2, axis=2))))
    diff = xf - xr
    offset = diff[:, :, :2].mean(axis=1, keepdims=True)
    shape = diff.copy()
    shape[:, :, :2] -= offset
    return {"rel_rms": float(np.sqrt(np.mean(np.sum(diff**2, axis=2)))) / disp,
            "rel_rms_without_xy_drift": float(np.sqrt(np.mean(np.sum(shape**2, axis=2)))) / disp,
            "rel_rms_without_rigid_motion": float(np.sqrt(np.mean(rigid_residual(xf, xr)))) / disp,
            "drift_rms_mm": float(np.sqrt(np.mean(np.sum(offset**2, axis=2)))), "motion_rms_mm": disp}


def compare_over_time(name: str, ref: dict, other: dict, seconds: float, geom: LegGeometry = DEFAULT_LEG) -> dict:
    """How run ``other`` drifts from run ``ref`` (both ``{"positions", "centre"}``, ``seconds`` long): node
    error and crawl distance over [0, t] at each of :data:`HORIZONS` up to ``seconds``, each second's RMS
    error (mm), the whole run's error without drift / rigid motion, the disk's share of the squared error.
    Prints a line."""
    frame_dt = FRAME_EVERY * SimParams().dt
    n = min(len(ref["positions"]), len(other["positions"]))
    xf, xr = ref["positions"][:n], other["positions"][:n]
    seconds = min(seconds, round(n * frame_dt, 6))  # a partial run: up to its last frame
    horizons = {}
    for t in sorted({h for h in HORIZONS if h < seconds} | {seconds}):
        k = int(round(t / frame_dt))
        m = metrics({key: ref[key][:k] for key in ("positions", "centre")},
                    {key: other[key][:k] for key in ("positions", "centre")})
        horizons[f"{t:g}"] = {key: m[key] for key in ("rel_rms", "distance_full_cm", "distance_reduced_cm",
                                                      "distance_rel_err")}
    sq = np.sum((xf - xr) ** 2, axis=2)
    per_second = int(round(1.0 / frame_dt))
    disk_nodes = crawler_meshes(geom)[1].num_nodes
    row = {"horizons": horizons,
           "window_rms_mm": [float(np.sqrt(sq[i:i + per_second].mean())) for i in range(0, n - per_second + 1,
                                                                                       per_second)],
           "split": error_split(xf, xr), "disk_share_of_squared_error": float(sq[:, :disk_nodes].sum() / sq.sum())}
    last = horizons[f"{seconds:g}"]
    print(f"{name}: node error " + ", ".join(f"{t} s {v['rel_rms'] * 100:.2f}%" for t, v in horizons.items())
          + f"; without rigid motion {row['split']['rel_rms_without_rigid_motion'] * 100:.2f}%; distance "
          f"{last['distance_full_cm'] * 10:.3f} vs {last['distance_reduced_cm'] * 10:.3f} mm "
          f"({last['distance_rel_err'] * 100:.1f}%)", flush=True)
    return row


def plot_accuracy(rows: dict[str, dict], title: str, path: Path) -> None:
    """Error against horizon and second by second, one line per animation (rows of :func:`compare_over_time`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for i, (name, row) in enumerate(rows.items()):
        ts = [float(t) for t in row["horizons"]]
        ax1.plot(ts, [v["rel_rms"] * 100 for v in row["horizons"].values()], "o-", color=f"C{i}", ms=3, label=name)
        ax2.plot(np.arange(len(row["window_rms_mm"])) + 0.5, row["window_rms_mm"], "-", color=f"C{i}", label=name)
    ax1.axhline(2.0, color="k", lw=0.8, ls=":")
    ax1.set(xlabel="horizon (s)", ylabel="relative RMS node error (%)", title="error over [0, horizon]")
    ax2.set(xlabel="time (s)", ylabel="RMS node error in the second (mm)", title="error, second by second")
    ax1.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")


# --- full-order reference runs ---------------------------------------------------------------------------

def scale_young(scene: Scene, rel: float) -> Scene:
    """Every part's Young's moduli times ``1 + rel`` (each part gets its own copy of its mesh); returns ``scene``."""
    for part in scene.parts:
        part.mesh = dataclasses.replace(part.mesh, materials=[dataclasses.replace(m, young=m.young * (1 + rel))
                                                              for m in part.mesh.materials])
    return scene


def perturbed(name: str) -> tuple[SimParams, Callable[[Scene], FullModel]]:
    """``(parameters, full-model constructor)`` of a perturbation in :data:`PERTURBATIONS` or
    :data:`MATERIAL_PERTURBATIONS`."""
    if name in PERTURBATIONS:
        return PERTURBATIONS[name](), FullModel
    rel = MATERIAL_PERTURBATIONS[name]
    return SimParams(), lambda scene: FullModel(scale_young(scene, rel))


def full_path(name: str, seconds: float, geom: LegGeometry, p_top: float, perturb: str | None = None) -> Path:
    """The cache file of a full-order run."""
    suffix = (f"_{perturb}" if perturb else "") + friction_solver.tag()
    return cache_dir() / f"bench_full_{seconds:g}s{snapshot_tag(geom, p_top)}_{name}{suffix}.npz"


def resumable_full_run(design, nreg: int, targets, seconds: float, slew: float, geom: LegGeometry, checkpoint: Path,
                       params: SimParams | None = None, model_cls=FullModel, checkpoint_every: int = 100) -> dict:
    """:func:`~coopt_soft_fem.reduction.snapshots.animate` at full order (the same steps and frames), saved to
    ``checkpoint`` every ``checkpoint_every`` steps (state, pressures, frames, CPU so far) and resumed from it."""
    scene = crawler_scene(design, geom, params or SimParams())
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
        p = p + np.clip(np.asarray(targets(k * h), dtype=float) - p, -slew * h, slew * h)
        if not model.step(p):
            break
        if (k + 1) % FRAME_EVERY == 0:
            pos.append(model.positions().copy())
            centre.append(model.centre(0))
        if (k + 1) % checkpoint_every == 0 and k + 1 < steps:
            tmp = checkpoint.with_suffix(".tmp.npz")
            np.savez(tmp, step=k + 1, p=p, x=model.x, v=model.v, time=model.time,
                     cpu_s=cpu_before + time.process_time() - c0, positions=np.asarray(pos), centre=np.asarray(centre))
            os.replace(tmp, checkpoint)
    return {"positions": np.asarray(pos), "centre": np.asarray(centre), "unstable": model.unstable,
            "reason": model.reason, "cpu_s": cpu_before + time.process_time() - c0}


def run_full(seconds: float, geom: LegGeometry = DEFAULT_LEG, p_top: float = DEFAULT_P_TOP, only: str | None = None,
             perturb: str | None = None) -> None:
    """The full-order runs not cached yet (of ``only`` if given), each into its own cache file."""
    params, model_cls = perturbed(perturb) if perturb else (None, FullModel)
    for name, (design, nreg, targets) in animations(seconds, p_top).items():
        path = full_path(name, seconds, geom, p_top, perturb)
        if (only and name != only) or path.exists():
            continue
        res = resumable_full_run(design, nreg, targets, seconds, rate(p_top), geom, path.with_suffix(".checkpoint.npz"),
                                 params=params, model_cls=model_cls)
        meta = {"cpu_s": res["cpu_s"], "unstable": bool(res["unstable"]), "reason": res["reason"]}
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, positions=res["positions"], centre=res["centre"], meta=np.array(json.dumps(meta)))
        path.with_suffix(".checkpoint.npz").unlink(missing_ok=True)
        print(f"full {name}{' ' + perturb if perturb else ''}: {res['cpu_s']:.0f} s CPU for {seconds:g} s"
              f"{' UNSTABLE: ' + str(res['reason']) if res['unstable'] else ''}", flush=True)


def load_full(name: str, seconds: float, geom: LegGeometry = DEFAULT_LEG, p_top: float = DEFAULT_P_TOP,
              perturb: str | None = None, partial: bool = False) -> dict | None:
    """A cached full run (``{"positions", "centre", "cpu_s", ...}``), or with ``partial`` the frames so far of
    one still running (its checkpoint); None (and a line naming the command) if there is none."""
    path = full_path(name, seconds, geom, p_top, perturb)
    checkpoint = path.with_suffix(".checkpoint.npz")
    if not path.exists() and partial and checkpoint.exists():
        with np.load(checkpoint) as z:
            print(f"{name}: the first {int(z['step']) * SimParams().dt:g} s of the {seconds:g}-s full run (checkpoint)")
            return {"positions": z["positions"], "centre": z["centre"], "cpu_s": float(z["cpu_s"]), "partial": True}
    if not path.exists():
        mesh = "" if geom.refine == 1 else f" --refine {geom.refine} --p-top {p_top:g}"
        print(f"{name}: no full-order run cached; run bench/soft_fem/bench_reduction.py --stage full "
              f"--seconds {seconds:g}{mesh} --only {name}" + (f" --perturb {perturb}" if perturb else ""))
        return None
    with np.load(path) as z:
        return {"positions": z["positions"], "centre": z["centre"]} | json.loads(str(z["meta"]))


# --- reduced runs ----------------------------------------------------------------------------------------

def reductions(geom: LegGeometry, p_top: float, mode_tol: float, hyper_tol: float, preset: str | None = None):
    """The cached (leg, disk) reductions of ``preset`` if given, else of the tolerances."""
    return load_reductions(geom, mode_tol, hyper_tol, p_top, get_preset(preset) if preset else None)


def run_reduced(seconds: float, geom: LegGeometry, p_top: float, leg, disk, only: str | None = None,
                tangent_every: int = 1) -> dict:
    """The animations (or ``only`` that one) on the reductions ``leg`` and ``disk``: per animation its frames and
    its CPU seconds (model construction and recording included)."""
    out = {}
    for name, (design, nreg, targets) in animations(seconds, p_top).items():
        if only and name != only:
            continue
        c0 = time.process_time()
        res = animate(design, nreg, targets, seconds, geom, SimParams(tangent_every=tangent_every), rate=rate(p_top),
                      every=FRAME_EVERY, model_cls=ReducedModel, leg_reduction=leg, disk_reduction=disk)
        out[name] = {"positions": res["positions"], "centre": res["centre"], "cpu_s": time.process_time() - c0,
                     "unstable": bool(res["unstable"])}
    return out


def sizes(leg, disk) -> dict:
    return {"leg_modes": leg.num_modes, "leg_elements": len(leg.elements), "disk_modes": disk.num_modes,
            "disk_elements": len(disk.elements)}


def accuracy(seconds: float, geom: LegGeometry, p_top: float, mode_tol: float, hyper_tol: float,
             preset: str | None, only: str | None = None, partial: bool = False) -> None:
    """A reduction against the cached full runs, horizon by horizon (:func:`compare_over_time`)."""
    leg, disk = reductions(geom, p_top, mode_tol, hyper_tol, preset)
    red = run_reduced(seconds, geom, p_top, leg, disk, only)
    rows = {}
    for name, run in red.items():
        ref = load_full(name, seconds, geom, p_top, partial=partial)
        if ref is None:
            continue
        rows[name] = compare_over_time(name, ref, run, seconds, geom) | {
            "full_cpu_s": ref["cpu_s"], "reduced_cpu_s": run["cpu_s"], "cpu_ratio": ref["cpu_s"] / run["cpu_s"],
            "unstable": bool(run["unstable"] or ref.get("unstable", False)), "partial": bool(ref.get("partial"))}
    if not rows:
        return
    label = reduction_label(mode_tol, hyper_tol, preset)
    key = result_key("accuracy", seconds, geom, p_top, label)
    record(OUT / "reduction.json", key, {"animations": rows, **sizes(leg, disk)},
           f"reduction {label} against full order on the test animations over {seconds:g} s")
    n = sizes(leg, disk)
    plot_accuracy(rows, f"{mesh_label(geom, p_top)} mesh, reduction {label} ({n['leg_modes']} leg modes, "
                  f"{n['leg_elements']} elements), {friction_solver.solver()} friction, {seconds:g}-s runs",
                  OUT / f"{key.replace('/', '_')}.png")


def step_cpu(model, nreg: int, targets, seconds: float, slew: float = RATE, warmup: int = 3) -> float:
    """CPU seconds of stepping ``model`` through the first ``seconds`` of an animation (pressures slewed at
    ``slew`` sim kPa/s), after ``warmup`` untimed steps (a model's first steps load its compiled kernels)."""
    h = model.scene.params.dt
    p = np.zeros(nreg)
    model.reset()
    for k in range(warmup):
        p = p + np.clip(np.asarray(targets(k * h)) - p, -slew * h, slew * h)
        model.step(p)
    model.reset()
    p = np.zeros(nreg)
    c0 = time.process_time()
    for k in range(int(round(seconds / h))):
        p = p + np.clip(np.asarray(targets(k * h)) - p, -slew * h, slew * h)
        model.step(p)
    return time.process_time() - c0


REDUCED_REPEATS = 3  # reduced runs before and after the full one: a shared VM's speed drifts over minutes


def speed(seconds: float, geom: LegGeometry, p_top: float, mode_tol: float, hyper_tol: float, preset: str | None,
          only: str | None = None) -> None:
    """CPU of the steps, full vs reduced, back to back in this process (see the module's docstring)."""
    leg, disk = reductions(geom, p_top, mode_tol, hyper_tol, preset)
    rows = {}
    for name, (design, nreg, targets) in animations(6.0, p_top).items():
        if only and name != only:
            continue

        def cpu(*reds, design=design, nreg=nreg, targets=targets):
            scene = crawler_scene(design, geom, SimParams(), *reds)
            scene.n_regulators = nreg
            return step_cpu((ReducedModel if reds else FullModel)(scene), nreg, targets, seconds, rate(p_top))

        reduced = [cpu(leg, disk) for _ in range(REDUCED_REPEATS)]
        full = cpu()
        reduced += [cpu(leg, disk) for _ in range(REDUCED_REPEATS)]
        med = float(np.median(reduced))
        rows[name] = {"full_cpu_s": full, "reduced_cpu_s": med, "reduced_cpu_s_runs": reduced, "speedup": full / med,
                      "seconds": seconds, "load": os.getloadavg()[0]}
        print(f"{name}: full {full:.2f} s, reduced {med:.3f} s CPU (median, {min(reduced):.3f}-{max(reduced):.3f}) "
              f"for {seconds:g} s -> {full / med:.0f}x (load {os.getloadavg()[0]:.2f})", flush=True)
    label = reduction_label(mode_tol, hyper_tol, preset)
    record(OUT / "reduction.json", result_key("speed", seconds, geom, p_top, label), rows | sizes(leg, disk),
           f"CPU of the steps, full and reduced order ({label}) back to back, first {seconds:g} s of each animation")


# --- the 20-s episode ------------------------------------------------------------------------------------

def episode_env(tangent_every: int = 1):
    """The 6-leg crawler (design 1, 2, 3, 0, 1, 2, 3, 0) as a reduced-order episode environment."""
    from coopt_soft_fem.simulator import SoftFemSimulator
    from coopt_soft_fem.space import SoftCrawlerSpace
    from coopt_soft_fem.task import CrawlTask

    sim = SoftFemSimulator(tangent_every=tangent_every, friction_solver=friction_solver.solver())
    space, task = SoftCrawlerSpace(), CrawlTask()
    space.name, task.name = "soft_crawler", "crawl"
    return sim.make_env(space, (1, 2, 3, 0, 1, 2, 3, 0), task)


def run_episode(env, rng) -> float:
    """One 20-s episode under uniformly random pressure targets; returns the return (cm)."""
    env.reset()
    done, ret = False, 0.0
    while not done:
        _, r, term, trunc, _ = env.step(rng.uniform(0, 90, 3))
        ret += r
        done = term or trunc
    return ret


def episode(repeats: int = 3) -> None:
    res = {}
    for te in (1, 4):
        env, rng = episode_env(te), np.random.default_rng(0)
        cpus = []  # the first repeat includes loading the compiled kernels (about 0.5 s from numba's cache)
        for _ in range(repeats):
            c0 = time.process_time()
            run_episode(env, rng)
            cpus.append(time.process_time() - c0)
        res[f"tangent_every_{te}"] = {"cpu_s": cpus, "load": os.getloadavg()[0]}
        print(f"20-s episode, 6 legs, tangent_every={te}: CPU {np.round(cpus, 2)} s, load {os.getloadavg()[0]:.2f}",
              flush=True)
    record(OUT / "reduction.json", f"episode_20s/default/0.0032_0.001/{friction_solver.solver()}", res,
           "CPU of a 20-s episode of the 6-leg reduced crawler (1,2,3,0,1,2,3,0) under random pressures")


def profile(top: int = 12) -> None:
    """Where a 20-s 6-leg episode spends its time: shares of the profiled time by function (cProfile)."""
    import cProfile
    import pstats

    env, rng = episode_env(), np.random.default_rng(0)
    run_episode(env, rng)  # compile / load the kernels first
    c0 = time.process_time()
    run_episode(env, rng)
    cpu = time.process_time() - c0
    prof = cProfile.Profile()
    prof.runcall(run_episode, env, rng)
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in stats.values())
    rows = sorted(((v[2], f"{Path(k[0]).name}:{k[2]}") for k, v in stats.items()), reverse=True)[:top]
    print(f"20-s episode, 6 legs: {cpu:.2f} s CPU unprofiled; own-time shares:", flush=True)
    for t, name in rows:
        print(f"  {t / total * 100:5.1f}%  {name}", flush=True)


# --- the tolerance grid ----------------------------------------------------------------------------------

GRID = [(m, e) for m in (0.01, 0.0032, 0.001) for e in (0.01, 0.001, 0.0001)]


def grid(seconds: float) -> None:
    """Mean node error against the reduced CPU time of the four animations, every grid reduction (figure 5.8)."""
    refs = {name: load_full(name, seconds) for name in animations(seconds)}
    if any(ref is None for ref in refs.values()):
        raise SystemExit("the full-order runs are missing (see above)")
    rows = []
    for m, e in GRID:
        leg, disk = reductions(DEFAULT_LEG, DEFAULT_P_TOP, m, e)
        red = run_reduced(seconds, DEFAULT_LEG, DEFAULT_P_TOP, leg, disk)
        per = {name: metrics(refs[name], red[name]) | {"reduced_cpu_s": red[name]["cpu_s"]} for name in red}
        rows.append({"mode_tol": m, "hyper_tol": e, **sizes(leg, disk), "animations": per,
                     "mean_l2_mm": float(np.mean([v["mean_l2_mm"] for v in per.values()])),
                     "total_reduced_cpu_s": float(sum(v["reduced_cpu_s"] for v in per.values()))})
        print(f"mode {m:g} / ECSW {e:g}: {leg.num_modes} modes, {len(leg.elements)} elements, mean node error "
              f"{rows[-1]['mean_l2_mm']:.3f} mm, {rows[-1]['total_reduced_cpu_s']:.1f} s CPU", flush=True)
    record(OUT / "reduction.json", f"grid_{seconds:g}s/default/grid/{friction_solver.solver()}", {"rows": rows},
           "3 x 3 tolerance grid (thesis figure 5.8): mean node error and reduced CPU of the four animations")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    for r in rows:
        chosen = (r["mode_tol"], r["hyper_tol"]) == (0.0032, 0.001)
        ax.scatter(r["total_reduced_cpu_s"], r["mean_l2_mm"], c="red" if chosen else "C0", zorder=3)
        ax.annotate(f"{r['mode_tol']:g}/{r['hyper_tol']:g}", (r["total_reduced_cpu_s"], r["mean_l2_mm"]), fontsize=7)
    ax.set_xlabel("CPU time to simulate the 4 test animations (s, reduced, one thread)")
    ax.set_ylabel("mean node error (mm)")
    ax.set_yscale("log")
    ax.set_title("MOR tolerance grid (mode tol / ECSW tol)")
    fig.tight_layout()
    fig.savefig(OUT / "fig58.png", dpi=130)


# --- command line ----------------------------------------------------------------------------------------

def add_mesh_and_reduction(ap: argparse.ArgumentParser) -> None:
    """The options that pick the mesh and the reduction (shared with diagnose.py)."""
    ap.add_argument("--refine", type=int, default=1, help="leg mesh refinement (LegGeometry.refine; 2: 7,776 tets)")
    ap.add_argument("--p-top", type=float, default=None,
                    help="sim kPa of real 90 kPa (default 343.5; the refined mesh needs 240)")
    ap.add_argument("--mode-tol", type=float, default=0.0032)
    ap.add_argument("--hyper-tol", type=float, default=0.001)
    ap.add_argument("--preset", default=None, help="a reduction preset (e.g. accurate) instead of the tolerances")
    ap.add_argument("--only", default=None, choices=list(animations(6.0)), help="one animation")


def mesh_of(args) -> tuple[LegGeometry, float]:
    return LegGeometry(refine=args.refine), args.p_top if args.p_top is not None else DEFAULT_P_TOP


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stage", required=True, choices=("full", "accuracy", "speed", "episode", "profile", "grid"))
    ap.add_argument("--seconds", type=float, default=None, help="simulated seconds (default 6; speed: 2)")
    add_mesh_and_reduction(ap)
    ap.add_argument("--perturb", default=None, choices=(*PERTURBATIONS, *MATERIAL_PERTURBATIONS),
                    help="full: a full model with this parameter changed")
    ap.add_argument("--partial", action="store_true", help="accuracy: also against unfinished full runs")
    args = ap.parse_args()
    geom, p_top = mesh_of(args)
    seconds = args.seconds if args.seconds is not None else (2.0 if args.stage == "speed" else 6.0)
    if args.stage == "full":
        run_full(seconds, geom, p_top, args.only, args.perturb)
    elif args.stage == "accuracy":
        accuracy(seconds, geom, p_top, args.mode_tol, args.hyper_tol, args.preset, args.only, args.partial)
    elif args.stage == "speed":
        speed(seconds, geom, p_top, args.mode_tol, args.hyper_tol, args.preset, args.only)
    elif args.stage == "episode":
        episode()
    elif args.stage == "profile":
        profile()
    else:
        grid(seconds)


if __name__ == "__main__":
    from coopt_core.errors import CooptError

    try:
        main()
    except CooptError as err:  # a missing reduction names the command that builds it
        sys.exit(f"{Path(__file__).name}: error: {err}")
