"""How well N-LIMB's universal controller does on designs it did not choose (cf. thesis figure 4.6).

Run: python bench/grammar/generalization.py NLIMB_RUN_DIR RANDOM_SEARCH_RUN_DIR

Loads the final controller of an N-LIMB (``coopt``) run and evaluates it, deterministically over 5
episodes, on the top designs of a ``random_search`` run, each of which had its own controller
trained for it; prints the ratio of the two returns per design.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main(nlimb_dir: str, random_dir: str) -> None:
    from coopt_core.runner import Run, load_run_config

    ctx, algo = Run(load_run_config(Path(nlimb_dir)), Path(nlimb_dir)).load_finished()
    top = json.loads((Path(random_dir) / "designs" / "top_k.json").read_text())
    ratios = []
    for entry in top:
        design = ctx.space.from_json(entry["design"])
        universal = algo.trainer.evaluate(design, episodes=5, seed=0)
        own = float(entry["score"])
        ratios.append(universal / own if own > 0 else float("nan"))
        print(f"own controller {own:8.1f}   N-LIMB universal controller {universal:8.1f}   ratio {ratios[-1]:.2f}")
    good = [r for r in ratios if r == r]
    print(f"mean ratio over {len(good)} designs with positive own return: {sum(good) / len(good):.2f}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
