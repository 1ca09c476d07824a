"""Reduced vs full order on the four test animations, the 3x3 tolerance grid (thesis fig. 5.8), and
the wall time of a 20-s episode of a 6-leg reduced robot on one core.

Usage:
    python bench/soft_fem/bench_reduction.py [--seconds 6] [--stage all|full|grid|episode|speed|profile]
        [--preset NAME] [--refine R] [--tag NAME]

``profile`` shows where a 20-s 6-leg episode spends its time (cProfile, own time per function).
``speed`` times full and reduced order back to back in one process (CPU time of the steps, each
animation), the fair ratio on a shared machine; ``grid`` reports wall-time ratios against the
cached full-order runs, whose wall times were measured when those runs were made.

Needs the reductions in the cache: ``python -m coopt_soft_fem.build_reductions --grid``.
Full-order trajectories are cached in ``$COOPT_SOFT_FEM_CACHE/bench_full_<s>s.npz``.
Writes ``bench/soft_fem/results/reduction.json`` (``reduction_<s>s.json`` for other durations than 6 s,
e.g. ``--stage full --seconds 20`` for the 20-s crawl distances) and ``fig58.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import friction_solver  # noqa: E402
import numpy as np  # noqa: E402
from coopt_soft_fem.env import PressureMap  # noqa: E402
from coopt_soft_fem.fem.mesh import DEFAULT_LEG, LegGeometry  # noqa: E402
from coopt_soft_fem.fem.model import FullModel  # noqa: E402
from coopt_soft_fem.fem.reduced import ReducedModel  # noqa: E402
from coopt_soft_fem.fem.scene import Scene, SimParams  # noqa: E402
from coopt_soft_fem.reduction.build import cache_dir, load_reductions  # noqa: E402
from coopt_soft_fem.reduction.presets import ReductionPreset, get_preset  # noqa: E402
from coopt_soft_fem.reduction.snapshots import TEST_ANIMATION_DESIGNS, animate, gray_code  # noqa: E402

friction_solver.apply()  # COOPT_BENCH_FRICTION_SOLVER, for every model any benchmark builds

OUT = Path(__file__).resolve().parent / "results"
PMAP = PressureMap()
RATE = 150.0 * PMAP.slope  # simulated kPa/s
FWD = np.array([np.cos(np.radians(22.5)), np.sin(np.radians(22.5))])


PERTURBATIONS = {  # name: full-order parameters a hair away from the defaults
    "gravity_1e-6": dataclasses.replace(SimParams(), gravity=(0.0, 0.0, -9800.0 * (1 + 1e-6))),
    "friction_1e-3": dataclasses.replace(SimParams(), contact=dataclasses.replace(SimParams().contact,
                                                                                  friction=1.2 * (1 + 1e-3))),
}
# name: relative change of every Young's modulus of the full model. Where PERTURBATIONS are hairs, these
# are of the size of a material's calibration error (and of a reduction's ~1% shape error): how far the
# full model's own trajectories move under them puts a node-error target in scale.
MATERIAL_PERTURBATIONS = {"young_1e-2": 1e-2, "young_1e-3": 1e-3}


def scale_young(scene: Scene, rel: float) -> Scene:
    """Every part's Young's moduli times ``1 + rel`` (each part gets its own copy of its mesh); returns ``scene``."""
    for part in scene.parts:
        part.mesh = dataclasses.replace(part.mesh, materials=[dataclasses.replace(m, young=m.young * (1 + rel))
                                                              for m in part.mesh.materials])
    return scene


def perturbed(name: str) -> tuple[SimParams, Callable[[Scene], FullModel]]:
    """``(parameters, full-model constructor)`` of a perturbation named in :data:`PERTURBATIONS` or
    :data:`MATERIAL_PERTURBATIONS` (for ``animate(..., params, model_cls=...)``)."""
    if name in PERTURBATIONS:
        return PERTURBATIONS[name], FullModel
    rel = MATERIAL_PERTURBATIONS[name]
    return SimParams(), lambda scene: FullModel(scale_young(scene, rel))


def animations(seconds: float, p_top: float = 343.5):
    """The four test animations of the thesis (design, regulators, targets(t) in simulator kPa).

    ``p_top`` is the simulated pressure of real 90 kPa: the targets are the default map's scaled by
    ``p_top / 343.5`` (a map proportional to the default one; rate-limit them at ``RATE`` times that)."""
    k = p_top / 343.5
    if k != 1.0:
        return {name: (d, n, lambda t, f=f: k * np.asarray(f(t))) for name, (d, n, f) in animations(seconds).items()}
    hi = float(PMAP(np.array([90.0]))[0])
    verts = gray_code(4)
    hold = seconds / len(verts)

    def hamiltonian(t):
        return verts[min(int(t / hold), 15)] * hi

    def baseline(t):
        w = 2 * np.pi * t / 4.0
        real = np.array([45 + 45 * np.sin(w), 45 + 45 * np.sin(w - np.radians(110)), 0.0])
        return PMAP(real)

    def alternate(t):
        on = int(t / 1.0) % 2 == 0
        return np.array([hi if on else 0.0, 0.0 if on else hi, 0.0])

    d = TEST_ANIMATION_DESIGNS
    return {
        "hamiltonian": (d["hamiltonian"], 4, hamiltonian),
        "baseline_gait": (d["baseline_gait"], 3, baseline),
        "two_legs_90deg": (d["two_legs_90deg"], 3, alternate),
        "six_legs_two_groups": (d["six_legs_two_groups"], 3, alternate),
    }


def metrics(full: dict, red: dict) -> dict:
    n = min(len(full["positions"]), len(red["positions"]))
    xf, xr = full["positions"][:n], red["positions"][:n]
    err = np.linalg.norm(xf - xr, axis=2)
    rest = full["positions"][0]
    disp_rms = float(np.sqrt(np.mean(np.sum((xf - rest[None]) ** 2, axis=2))))
    dist_f = float((full["centre"][n - 1, :2] - full["centre"][0, :2]) @ FWD) / 10.0
    dist_r = float((red["centre"][n - 1, :2] - red["centre"][0, :2]) @ FWD) / 10.0
    return {"mean_l2_mm": float(err.mean()), "rms_mm": float(np.sqrt(np.mean(err**2))),
            "rel_rms": float(np.sqrt(np.mean(err**2)) / max(disp_rms, 1e-12)), "motion_rms_mm": disp_rms,
            "distance_full_cm": dist_f, "distance_reduced_cm": dist_r,
            "distance_rel_err": abs(dist_r - dist_f) / max(abs(dist_f), 1e-9)}


def rigid_residual(xf: np.ndarray, xr: np.ndarray) -> np.ndarray:
    """Squared node distances ``(T, N)`` left after the best rigid motion of each reduced frame onto the full one."""
    out = np.empty(xf.shape[:2])
    for t, (a, b) in enumerate(zip(xf, xr)):
        ca, cb = a.mean(0), b.mean(0)
        u, _, vt = np.linalg.svd((b - cb).T @ (a - ca))
        d = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
        out[t] = np.sum((a - ca - (b - cb) @ (vt.T @ d @ u.T).T) ** 2, axis=1)
    return out


def error_split(xf: np.ndarray, xr: np.ndarray) -> dict:
    """Relative RMS node error of reduced frames ``xr`` against full ones ``xf`` (both ``(T, N, 3)``): all
    of it, without the mean horizontal offset of the whole robot, and without each frame's best rigid
    motion (what is left is shape), with the offset's RMS and the full run's RMS motion (mm)."""
    disp = float(np.sqrt(np.mean(np.sum((xf - xf[0][None]) ** 2, axis=2))))
    diff = xf - xr
    offset = diff[:, :, :2].mean(axis=1, keepdims=True)
    shape = diff.copy()
    shape[:, :, :2] -= offset
    return {"rel_rms": float(np.sqrt(np.mean(np.sum(diff**2, axis=2)))) / disp,
            "rel_rms_without_xy_drift": float(np.sqrt(np.mean(np.sum(shape**2, axis=2)))) / disp,
            "rel_rms_without_rigid_motion": float(np.sqrt(np.mean(rigid_residual(xf, xr)))) / disp,
            "drift_rms_mm": float(np.sqrt(np.mean(np.sum(offset**2, axis=2)))), "motion_rms_mm": disp}


def run_full(seconds: float, tie: str = "nodes", geom: LegGeometry = DEFAULT_LEG) -> dict:
    """The four animations at full order (cached; ``tie`` as in ``crawler_scene``; ``geom`` the leg,
    whose ``refine`` other than 1 tags the cache file ``_r<refine>``, and a friction solver other than
    the default its name)."""
    tag = ("" if tie == "nodes" else "_" + tie) + ("" if geom.refine == 1 else f"_r{geom.refine}")
    tag += friction_solver.tag()
    path = cache_dir() / f"bench_full_{seconds:g}s{tag}.npz"
    if path.exists():
        with np.load(path) as z:
            return json.loads(str(z["meta"])) | {k: {"positions": z[f"{k}_pos"], "centre": z[f"{k}_ctr"]}
                                                 for k in animations(seconds)}
    out, meta = {}, {}
    for name, (design, nreg, targets) in animations(seconds).items():
        t0 = time.time()
        res = animate(design, nreg, targets, seconds, geom, SimParams(), rate=RATE, every=5, tie=tie)
        wall = time.time() - t0
        print(f"full {name}: {wall:.1f} s wall for {seconds} s{' UNSTABLE' if res['unstable'] else ''}", flush=True)
        out[name] = {"positions": res["positions"], "centre": res["centre"]}
        meta[f"{name}_wall"] = wall
        meta[f"{name}_unstable"] = bool(res["unstable"])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, meta=np.array(json.dumps(meta)),
                        **{f"{k}_pos": v["positions"] for k, v in out.items()},
                        **{f"{k}_ctr": v["centre"] for k, v in out.items()})
    return meta | out


def cached_reductions(geom: LegGeometry, mode_tol: float, hyper_tol: float, p_top: float,
                      preset: str | ReductionPreset | None = None):
    """The cached (leg, disk) reductions of ``preset`` (a name or a preset) if given, else of the tolerances."""
    return load_reductions(geom, mode_tol, hyper_tol, p_top, get_preset(preset) if isinstance(preset, str) else preset)


def run_reduced(seconds: float, mode_tol: float, hyper_tol: float, tangent_every: int = 1,
                geom: LegGeometry = DEFAULT_LEG, p_top: float = 343.5,
                preset: str | ReductionPreset | None = None, only: str | None = None) -> dict:
    """The four animations (or ``only`` that one) on a cached reduction (of ``preset`` if given, else of
    the tolerances), at the pressure map whose top is ``p_top`` (see :func:`animations`): per animation
    its frames, wall and CPU seconds (model construction and recording included) and the sizes of both
    reductions."""
    leg, dsk = cached_reductions(geom, mode_tol, hyper_tol, p_top, preset)
    out = {}
    for name, (design, nreg, targets) in animations(seconds, p_top).items():
        if only and name != only:
            continue
        t0, c0 = time.time(), time.process_time()
        res = animate(design, nreg, targets, seconds, geom, SimParams(tangent_every=tangent_every),
                      rate=p_top / 343.5 * RATE, every=5, model_cls=ReducedModel, leg_reduction=leg,
                      disk_reduction=dsk)
        out[name] = {"positions": res["positions"], "centre": res["centre"], "wall": time.time() - t0,
                     "cpu": time.process_time() - c0, "unstable": bool(res["unstable"]),
                     "modes": leg.num_modes, "elements": len(leg.elements),
                     "disk_modes": dsk.num_modes, "disk_elements": len(dsk.elements)}
    return out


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


def episode_time(repeats: int = 3) -> dict:
    res = {}
    for te in (1, 4):
        env = episode_env(te)
        rng = np.random.default_rng(0)
        walls, cpus = [], []
        for _ in range(repeats):
            t0, c0 = time.time(), time.process_time()
            ret = run_episode(env, rng)
            walls.append(time.time() - t0)
            cpus.append(time.process_time() - c0)
        res[f"tangent_every_{te}"] = {"wall_s": walls, "cpu_s": cpus, "return_cm": ret, "load": os.getloadavg()[0]}
        print(f"20-s episode, 6 legs, tangent_every={te}: wall {np.round(walls, 2)} s, CPU {np.round(cpus, 2)} s, "
              f"load {os.getloadavg()[0]:.2f}", flush=True)
    return res


def profile_episode(top: int = 12) -> dict:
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
    shares = {name: t / total for t, name in rows}
    print(f"20-s episode, 6 legs: {cpu:.2f} s CPU unprofiled (load {os.getloadavg()[0]:.2f}); own-time shares:",
          flush=True)
    for name, share in shares.items():
        print(f"  {share * 100:5.1f}%  {name}", flush=True)
    return {"cpu_s": cpu, "own_time_share": shares, "load": os.getloadavg()[0]}


def _step_cpu(model, nreg: int, targets, seconds: float, reps: int = 1, rate: float | None = None,
              warmup: int = 0) -> float:
    """CPU seconds of stepping ``model`` through an animation (construction excluded), its pressures
    slewed at ``rate`` (simulator kPa/s; default ``RATE``), after ``warmup`` untimed steps (a model's
    first steps load its compiled kernels: ~0.2 s, a tenth of a refined reduced second)."""
    rate = RATE if rate is None else rate
    h = model.scene.params.dt
    p = np.zeros(nreg)
    model.reset()
    for k in range(warmup):
        p = p + np.clip(np.asarray(targets(k * h)) - p, -rate * h, rate * h)
        model.step(p)
    total = 0.0
    for _ in range(reps):
        model.reset()
        p = np.zeros(nreg)
        c0 = time.process_time()
        for k in range(int(round(seconds / h))):
            p = p + np.clip(np.asarray(targets(k * h)) - p, -rate * h, rate * h)
            model.step(p)
        total += time.process_time() - c0
    return total / reps


def speed_ratio(seconds: float = 6.0, preset: str | None = None, geom: LegGeometry = DEFAULT_LEG) -> dict:
    """CPU seconds, full vs reduced, on the first ``seconds`` of each test animation.

    Both run in this process one after the other (same load), timed with ``time.process_time``
    around the time steps only (model construction excluded; the reduced one is repeated 5 times,
    twice for a ``preset`` such as ``"accurate"``; ``None`` is the default reduction).
    """
    from coopt_soft_fem.fem.model import FullModel
    from coopt_soft_fem.fem.robot import crawler_scene

    leg, dsk = (load_reductions(geom, preset=get_preset(preset)) if preset
                else load_reductions(geom, 0.0032, 0.001))
    out = {}
    for name, (design, nreg, targets) in animations(6.0).items():
        scene = crawler_scene(design, geom, SimParams())
        scene.n_regulators = nreg
        full = _step_cpu(FullModel(scene), nreg, targets, seconds)
        scene = crawler_scene(design, geom, SimParams(), leg, dsk)
        scene.n_regulators = nreg
        red = _step_cpu(ReducedModel(scene), nreg, targets, seconds, reps=2 if preset else 5)
        out[name] = {"full_cpu_s": full, "reduced_cpu_s": red, "speedup": full / red, "seconds": seconds,
                     "load": os.getloadavg()[0]}
        print(f"{name}: full {full:.2f} s CPU, reduced {red:.3f} s CPU for {seconds:g} s -> {full / red:.0f}x "
              f"(load {os.getloadavg()[0]:.2f})", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--stage", default="all")
    ap.add_argument("--preset", default=None, help="reduction preset for --stage speed (default: the thesis's recipe)")
    ap.add_argument("--refine", type=int, default=1, help="leg mesh refinement (LegGeometry.refine)")
    ap.add_argument("--tag", default="", help="suffix of --stage speed's key (another machine or code)")
    args = ap.parse_args()
    geom = LegGeometry(refine=args.refine)
    OUT.mkdir(parents=True, exist_ok=True)
    # the 6-s runs are the reference report; other durations get their own file
    report_path = OUT / ("reduction.json" if args.seconds == 6.0 else f"reduction_{args.seconds:g}s.json")
    report = json.loads(report_path.read_text()) if report_path.exists() else {}
    if args.stage == "all":  # single stages keep the full run's record and store their own load
        report["load_at_start"] = os.getloadavg()[0]
    if args.stage in ("all", "episode"):
        report["episode"] = episode_time()
        report_path.write_text(json.dumps(report, indent=2))
    if args.stage == "profile":
        report["episode_profile"] = profile_episode()
        report_path.write_text(json.dumps(report, indent=2))
    if args.stage in ("all", "speed"):
        key = "speed_cpu" + (f"_{args.preset}" if args.preset else "") + (f"_r{args.refine}" if args.refine > 1 else "")
        key += f"_{args.tag}" if args.tag else ""
        report[key] = speed_ratio(args.seconds, args.preset, geom)
        report_path.write_text(json.dumps(report, indent=2))
    if args.stage in ("all", "full", "grid"):
        full = run_full(args.seconds, geom=geom)
        report["full_wall_s" + (f"_r{args.refine}" if args.refine > 1 else "")] = {
            k: full[f"{k}_wall"] for k in animations(args.seconds)}
        if args.refine > 1 and args.stage == "full":  # its reductions are built separately
            report_path.write_text(json.dumps(report, indent=2))
            return
        grid = [(0.0032, 0.001)] + [(m, e) for m in (0.01, 0.0032, 0.001) for e in (0.01, 0.001, 0.0001)]
        if args.stage == "full":
            grid = grid[:1]
        rows = []
        for m, e in dict.fromkeys(grid):
            for te in ((1, 4) if (m, e) == (0.0032, 0.001) else (1,)):
                red = run_reduced(args.seconds, m, e, te, geom)
                per = {}
                for name in animations(args.seconds):
                    met = metrics(full[name], red[name])
                    met.update(wall_reduced_s=red[name]["wall"], cpu_reduced_s=red[name]["cpu"],
                               wall_full_s=full[f"{name}_wall"],
                               speedup=full[f"{name}_wall"] / red[name]["wall"], unstable=red[name]["unstable"])
                    per[name] = met
                row = {"mode_tol": m, "hyper_tol": e, "tangent_every": te, "leg_modes": red[name]["modes"],
                       "leg_elements": red[name]["elements"], "animations": per,
                       "mean_l2_mm": float(np.mean([v["mean_l2_mm"] for v in per.values()])),
                       "total_reduced_s": float(sum(v["wall_reduced_s"] for v in per.values())),
                       "total_reduced_cpu_s": float(sum(v["cpu_reduced_s"] for v in per.values())),
                       "load": os.getloadavg()[0]}
                rows.append(row)
                print(json.dumps({k: v for k, v in row.items() if k != "animations"}), flush=True)
                report["grid"] = rows
                report_path.write_text(json.dumps(report, indent=2))
        try:
            if args.stage == "full":
                raise RuntimeError("no grid to plot (stage full)")
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            fig, ax = plt.subplots(figsize=(5.5, 4))
            for r in rows:
                if r["tangent_every"] != 1:
                    continue
                chosen = (r["mode_tol"], r["hyper_tol"]) == (0.0032, 0.001)
                ax.scatter(r["total_reduced_cpu_s"], r["mean_l2_mm"], c="red" if chosen else "C0", zorder=3)
                ax.annotate(f"{r['mode_tol']:g}/{r['hyper_tol']:g}", (r["total_reduced_cpu_s"], r["mean_l2_mm"]),
                            fontsize=7)
            ax.set_xlabel("CPU time to simulate the 4 test animations (s, reduced, one thread)")
            ax.set_ylabel("mean node error (mm)")
            ax.set_yscale("log")
            ax.set_title("MOR tolerance grid (mode tol / ECSW tol)")
            fig.tight_layout()
            fig.savefig(OUT / "fig58.png", dpi=130)
        except Exception as exc:  # noqa: BLE001
            print("plot failed:", exc)
    report_path.write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
