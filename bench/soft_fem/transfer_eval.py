"""Sim-to-sim transfer: a soft co-optimization run's top designs and the expert baseline, replayed at
full order.

Run: python bench/soft_fem/transfer_eval.py COOPT_RUN_DIR EXPERT_RUN_DIR [--workers 2] [--limit K]
     [--phases 90,110,130] [--seconds S] [--no-accurate] [--out transfer]

Training and the design ranking use the cached reduction; this asks whether the ranking survives on
the full-order model of the same mesh. The policy is open loop (its input is the design and its own
last actions), so its 20 pressure commands do not depend on the simulator: they are computed once
and replayed on both models. The expert gait is replayed at the reduced model's best phase and the
``--phases`` around it (a full-order phase sweep costs 19 full-order episodes). Top designs come from
``COOPT_RUN_DIR/top_designs.json`` (``eval_top_designs.py``). A third model is the shipped
``sim.preset=accurate`` reduction (139 leg modes; ``--no-accurate`` leaves it out). One design's
replay is what ``coopt eval RUN sim.mode=full`` does for the run's final design.

Writes ``COOPT_RUN_DIR/<out>.json`` (distances, traces, CPU seconds) and ``<out>.png`` (forward
distance over time, one colour per design and model style).
"""

from __future__ import annotations

import argparse
import copy
import json
import multiprocessing as mp
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

_JOBS: dict = {}  # filled before the workers fork


def _replay_policy(key: str) -> dict:
    """One open-loop command sequence on one model: ``{"distance", "trace", "cpu_s", "unstable"}``."""
    sim, space, task, design, actions = _JOBS[key]
    c0 = time.process_time()
    env = sim.make_env(space, design, task)
    env.reset()
    trace, total, unstable = [0.0], 0.0, False
    for act in actions:
        _, r, term, trunc, info = env.step(act)
        total += r
        trace.append(total)
        if info.get("unstable"):
            unstable = True
        if term or trunc:
            break
    return {"distance": 0.0 if unstable else float(total), "trace": trace, "unstable": unstable,
            "cpu_s": time.process_time() - c0}


def _replay_expert(key: str) -> dict:
    from coopt_soft_fem.expert import sine_gait_distance

    sim, space, task, design, phase = _JOBS[key]
    c0 = time.process_time()
    out = sine_gait_distance(sim, design, task, phase)
    trace = [0.0] + [float(d) for t, d in out["trace"] if abs(t - round(t)) < 1e-6]
    return {"distance": out["distance"], "trace": trace, "unstable": out["unstable"],
            "cpu_s": time.process_time() - c0}


def _run(job: tuple[str, str]) -> tuple[str, dict]:
    kind, key = job
    res = (_replay_policy if kind == "policy" else _replay_expert)(key)
    print(f"{key:48s} {res['distance']:6.2f} cm  ({res['cpu_s']:.0f} s CPU)"
          f"{'  UNSTABLE' if res['unstable'] else ''}", flush=True)
    return key, res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("coopt_dir", type=Path)
    ap.add_argument("expert_dir", type=Path)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--limit", type=int, default=None, help="only the first K top designs")
    ap.add_argument("--phases", default="90,110,130", help="expert phases (deg) replayed at full order")
    ap.add_argument("--seconds", type=float, default=None, help="episode length override (for a quick check)")
    ap.add_argument("--no-accurate", action="store_true", help="leave out the sim.preset=accurate reduction")
    ap.add_argument("--out", default="transfer", help="output file stem in COOPT_RUN_DIR")
    args = ap.parse_args()

    from coopt_core.runner import Run, load_run_config

    ctx, algo = Run(load_run_config(args.coopt_dir), args.coopt_dir).load_finished()
    task = ctx.task
    if args.seconds is not None:
        task = copy.copy(task)
        task.params = {**task.params, "episode_seconds": float(args.seconds)}
    reduced = ctx.simulator
    full = copy.copy(reduced)
    full.mode = "full"
    sims = {"reduced": reduced, "full": full}
    if not args.no_accurate:
        from coopt_soft_fem.reduction.presets import get_preset

        accurate = copy.copy(reduced)
        accurate.preset, accurate._reductions = get_preset("accurate"), None
        accurate.reductions()  # loaded before the workers fork
        sims["accurate"] = accurate
    top = json.loads((args.coopt_dir / "top_designs.json").read_text())
    rows = top["designs"][: args.limit]
    sweep = json.loads((args.expert_dir / "phase_sweep.json").read_text())
    best_phase = max(sweep, key=lambda r: r["distance"])["phase"]
    phases = sorted({float(best_phase), *(float(p) for p in args.phases.split(",") if p)})
    expert_design = ctx.space.default()
    jobs = []
    for row in rows:
        design = ctx.space.from_json(row["design"])
        actions = algo.trainer.gait(design)  # open loop: the same commands on any model
        for mode, sim in sims.items():
            key = f"{mode} {list(row['design'])}"
            _JOBS[key] = (sim, ctx.space, task, design, actions)
            jobs.append(("policy", key))
    for phase in phases:
        for mode, sim in sims.items():
            key = f"{mode} expert {phase:g} deg"
            _JOBS[key] = (sim, ctx.space, task, expert_design, phase)
            jobs.append(("expert", key))
    jobs.sort(key=lambda j: ("full", "accurate", "reduced").index(j[1].split()[0]))  # the long episodes first
    t0 = time.time()
    if args.workers > 1:
        with mp.get_context("fork").Pool(args.workers) as pool:
            results = dict(pool.imap_unordered(_run, jobs))
    else:
        results = dict(map(_run, jobs))
    wall = time.time() - t0

    out: dict = {"designs": [], "expert": [], "wall_s": wall, "episode_seconds": task.params.get("episode_seconds"),
                 "models": list(sims)}
    for row in rows:
        out["designs"].append({"design": row["design"]} | {m: results[f"{m} {list(row['design'])}"] for m in sims})
    for phase in phases:
        out["expert"].append({"phase": phase} | {m: results[f"{m} expert {phase:g} deg"] for m in sims})
    best_full = max(out["expert"], key=lambda r: r["full"]["distance"])
    print(f"\nwall {wall:.0f} s; expert at full order: best of phases {phases} is {best_full['phase']:g} deg, "
          f"{best_full['full']['distance']:.2f} cm")
    def ratio(distance: float) -> str:
        expert = best_full["full"]["distance"]
        return f"{distance / expert:.2f}" if expert > 0 else "n/a"

    print(f"{'design':28s}" + "".join(f"{m + ' cm':>12s}" for m in sims) + f"{'full / expert(full)':>21s}")
    for d in out["designs"]:
        print(f"{str(d['design']):28s}" + "".join(f"{d[m]['distance']:12.2f}" for m in sims)
              + f"{ratio(d['full']['distance']):>21s}")
    for e in out["expert"]:
        label = f"expert {e['phase']:g} deg"
        print(f"{label:28s}" + "".join(f"{e[m]['distance']:12.2f}" for m in sims))
    (args.coopt_dir / f"{args.out}.json").write_text(json.dumps(out, indent=1))
    plot(out, args.coopt_dir / f"{args.out}.png")


def plot(out: dict, path: Path) -> None:
    """Forward distance over time of every replayed gait: shipped reduction dashed, full order solid,
    the accurate reduction (if any) dotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    entries = [(str(d["design"]), d) for d in out["designs"]]
    entries += [(f"expert, {e['phase']:g}°", e) for e in out["expert"]]
    for i, (label, e) in enumerate(entries):
        colour = f"C{i % 10}"
        for mode, style in (("reduced", "--"), ("accurate", ":"), ("full", "-")):
            if mode not in e:
                continue
            tr = e[mode]["trace"]
            ax.plot(np.arange(len(tr)), tr, style, color=colour, lw=1.6 if mode == "full" else 1.0,
                    label=f"{label}: {e['full']['distance']:.2f} cm full, {e['reduced']['distance']:.2f} reduced"
                    if mode == "full" else None)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("forward distance (cm)")
    ax.set_title("Learned designs and the expert gait: shipped reduction (dashed), "
                 + ("accurate reduction (dotted), " if "accurate" in out["models"] else "") + "full order (solid)",
                 fontsize=8)
    finish_figure(fig, ax, path, loc="upper left")


def finish_figure(fig, ax, path: Path, **legend) -> None:
    """Legend (``legend`` keywords), grid, tight layout; save to ``path`` and close."""
    import matplotlib.pyplot as plt

    ax.legend(fontsize=7, **legend)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


if __name__ == "__main__":
    main()
