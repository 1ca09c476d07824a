"""A soft co-optimization run's top designs, each under the final policy, against the expert baseline.

Run: python bench/soft_fem/eval_top_designs.py COOPT_RUN_DIR EXPERT_RUN_DIR

The top designs are the run's leaderboard (best sampled returns, ``designs/top_k.json``) plus the
distribution's mode; each is evaluated deterministically (one 20-s episode: the simulator and the
policy are deterministic). The baseline is the expert gait's best phase. Writes ``top_designs.json``
into the co-optimization run directory.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main(coopt_dir: Path, expert_dir: Path) -> None:
    from coopt_core.runner import Run, load_run_config

    ctx, algo = Run(load_run_config(coopt_dir), coopt_dir).load_finished()
    top = json.loads((coopt_dir / "designs" / "top_k.json").read_text())
    mode = json.loads((coopt_dir / "designs" / "best.json").read_text())["design"]
    candidates = [(entry["design"], entry["score"], "top sampled") for entry in top]
    if all(c[0] != mode for c in candidates):
        candidates.append((mode, float("nan"), "mode"))
    expert = max(json.loads((expert_dir / "phase_sweep.json").read_text()), key=lambda r: r["distance"])
    rows = []
    for design_json, sampled, why in candidates:
        distance = algo.trainer.evaluate(ctx.space.from_json(design_json), episodes=1, seed=ctx.seed)
        rows.append({"design": design_json, "why": why, "sampled_return": sampled, "distance_cm": distance,
                     "vs_expert": distance / expert["distance"]})
        print(f"{str(design_json):32s} {why:12s} sampled {sampled:6.2f}  deterministic {distance:6.2f} cm  "
              f"= {rows[-1]['vs_expert']:.2f} x expert", flush=True)
    print(f"expert baseline: phase {expert['phase']} deg, {expert['distance']:.2f} cm")
    out = {"expert": expert, "designs": rows}
    (coopt_dir / "top_designs.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
