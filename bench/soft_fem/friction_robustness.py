"""A soft co-optimization run's top designs and the expert gait under other floor friction coefficients.

Run: python bench/soft_fem/friction_robustness.py COOPT_RUN_DIR EXPERT_RUN_DIR [--mu 0.8,1.0,1.2,1.4,1.6]
     [--workers 2] [--preset accurate] [--retune-expert]

Training used mu = 1.2 (the thesis's value, itself an estimate); a design whose advantage needs that
exact value is a poor bet for a real floor. Each top design's open-loop commands (and the expert's
sine gait at its best phase) are replayed on the reduced model at every ``--mu``; the policy is not
retrained. ``--retune-expert`` also sweeps the expert's phase (0-180 deg, step 10) at every ``mu``,
so that the baseline is re-tuned where the learned commands are not. Writes
``COOPT_RUN_DIR/friction[_<preset>].json`` and ``.png`` (distance against mu).
"""

from __future__ import annotations

import argparse
import copy
import json
import multiprocessing as mp
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))
import transfer_eval as te  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("coopt_dir", type=Path)
    ap.add_argument("expert_dir", type=Path)
    ap.add_argument("--mu", default="0.8,1.0,1.2,1.4,1.6")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--preset", default=None, help="a reduction preset instead of the run's own reduction")
    ap.add_argument("--retune-expert", action="store_true", help="sweep the expert's phase at every mu")
    args = ap.parse_args()

    from coopt_soft_fem.reduction.presets import get_preset

    from coopt_core.runner import Run, load_run_config

    ctx, algo = Run(load_run_config(args.coopt_dir), args.coopt_dir).load_finished()
    base = ctx.simulator
    if args.preset:
        base = copy.copy(base)
        base.preset, base._reductions = get_preset(args.preset), None
    base.reductions()  # loaded before the workers fork
    mus = [float(m) for m in args.mu.split(",")]
    rows = json.loads((args.coopt_dir / "top_designs.json").read_text())["designs"]
    sweep = json.loads((args.expert_dir / "phase_sweep.json").read_text())
    phase = float(max(sweep, key=lambda r: r["distance"])["phase"])
    jobs = []
    for mu in mus:
        sim = base.with_params(contact=replace(base.params.contact, friction=mu))
        for row in rows:
            design = ctx.space.from_json(row["design"])
            key = f"mu {mu:g} {list(row['design'])}"
            te._JOBS[key] = (sim, ctx.space, ctx.task, design, algo.trainer.gait(design))
            jobs.append(("policy", key))
        for ph in range(0, 181, 10) if args.retune_expert else [phase]:
            key = f"mu {mu:g} expert {float(ph):g} deg"
            te._JOBS[key] = (sim, ctx.space, ctx.task, ctx.space.default(), float(ph))
            jobs.append(("expert", key))
    with mp.get_context("fork").Pool(args.workers) as pool:
        results = dict(pool.imap_unordered(te._run, jobs))
    names = [str(list(r["design"])) for r in rows] + [f"expert {phase:g} deg"]
    table = {name: [results[f"mu {mu:g} {name}"]["distance"] for mu in mus] for name in names}
    retuned = None
    if args.retune_expert:
        retuned = [max(((float(ph), results[f"mu {mu:g} expert {float(ph):g} deg"]["distance"])
                        for ph in range(0, 181, 10)), key=lambda t: t[1]) for mu in mus]
        table["expert, phase re-tuned at each mu"] = [d for _, d in retuned]
    print(f"\n{'gait':28s}" + "".join(f"{'mu ' + format(mu, 'g'):>9s}" for mu in mus))
    for name, ds in table.items():
        print(f"{name:28s}" + "".join(f"{d:9.2f}" for d in ds))
    if retuned:
        print("re-tuned expert phases: " + ", ".join(f"mu {mu:g}: {ph:g} deg" for mu, (ph, _) in zip(mus, retuned)))
    out = {"mu": mus, "distance_cm": table, "preset": args.preset, "trained_mu": ctx.simulator.params.contact.friction,
           "retuned_phases": None if retuned is None else [ph for ph, _ in retuned]}
    stem = "friction" + (f"_{args.preset}" if args.preset else "")
    (args.coopt_dir / f"{stem}.json").write_text(json.dumps(out, indent=1))
    plot(out, args.coopt_dir / f"{stem}.png")


def plot(out: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.2, 3.8))
    for i, (name, ds) in enumerate(out["distance_cm"].items()):
        expert = name.startswith("expert")
        style = ("s:" if "re-tuned" in name else "s--") if expert else "o-"
        ax.plot(out["mu"], ds, style, color="k" if expert else f"C{i}", label=name)
    ax.axvline(out["trained_mu"], color="0.6", lw=0.8, ls=":")
    ax.set_xlabel(f"floor friction coefficient mu (trained at {out['trained_mu']:g})")
    ax.set_ylabel("distance in 20 s (cm)")
    ax.set_title("Learned designs and the expert gait under other friction (commands not retrained)", fontsize=8)
    te.finish_figure(fig, ax, path, loc="upper left", bbox_to_anchor=(1.01, 1.0))


if __name__ == "__main__":
    main()
