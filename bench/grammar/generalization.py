"""How well N-LIMB's universal controller does on designs it did not choose (thesis figure 4.6).

Run: python bench/grammar/generalization.py NLIMB_RUN_DIR RANDOM_SEARCH_RUN_DIR... [--episodes 5]

The ``random_search`` run sampled designs uniformly (N-LIMB's initial design distribution) and trained
a controller for each. For every checkpoint the N-LIMB (``coopt``) run kept (``keep_checkpoints``,
plus its final one), this loads the universal controller as it was then and evaluates it,
deterministically, on each of those designs; the relative reward is the universal controller's
total return over the designs divided by their own controllers' total (designs whose own return
is not positive are left out of both sums, as a ratio to them means nothing). Several random-search
runs (e.g. the halves of a baseline run side by side) pool their designs. Writes
``generalization.json`` and ``generalization.png`` into the N-LIMB run directory.

The random-search run may still be running: its finished designs are read from its last checkpoint,
and evaluations already in ``generalization.json`` are reused, so a second call after the
baseline has finished only evaluates the designs it added.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("nlimb_dir", type=Path)
    parser.add_argument("random_dirs", type=Path, nargs="+")
    parser.add_argument("--episodes", type=int, default=5)
    args = parser.parse_args()

    from coopt_core.runner import CHECKPOINT, Run, load_run_config

    history = []
    for random_dir in args.random_dirs:
        _, baseline = Run(load_run_config(random_dir), random_dir).load_finished()
        history += baseline.history
    designs = [(d, float(s)) for d, s in history if float(s) > 0]
    print(f"{len(designs)} of {len(history)} baseline designs have a positive own return")

    out_path = args.nlimb_dir / "generalization.json"
    done_before: dict[tuple[float, str], float] = {}
    if out_path.exists():
        for point in json.loads(out_path.read_text())["points"]:
            for d, u in zip(point["designs"], point["universal_returns"]):
                done_before[(point["fraction"], json.dumps(d, sort_keys=True))] = u
    run = Run(load_run_config(args.nlimb_dir), args.nlimb_dir)
    checkpoints = sorted(run.kept_checkpoints().items())
    if not checkpoints or checkpoints[-1][0] < 1.0:
        checkpoints.append((1.0, args.nlimb_dir / CHECKPOINT))
    points = []
    for fraction, path in checkpoints:
        ctx, algo = run.load_finished(path)
        done, total = algo.progress()
        universal = []
        for d, _ in designs:
            key = (fraction, json.dumps(d, sort_keys=True))
            if key not in done_before:
                done_before[key] = algo.trainer.evaluate(ctx.space.from_json(d), episodes=args.episodes, seed=0)
            universal.append(done_before[key])
        own = [s for _, s in designs]
        ratio = sum(universal) / sum(own)
        points.append({"fraction": fraction, "env_steps": done, "relative_reward": ratio,
                       "designs": [d for d, _ in designs], "universal_returns": universal, "own_returns": own})
        print(f"at {done:>9,} steps ({fraction:.0%}): universal {sum(universal) / len(own):8.1f}   "
              f"own {sum(own) / len(own):8.1f}   relative reward {ratio:.2f}", flush=True)
    warmup = int(algo.warmup_steps) if hasattr(algo, "warmup_steps") else None
    out = {"nlimb_run": str(args.nlimb_dir), "random_runs": [str(d) for d in args.random_dirs],
           "episodes": args.episodes, "warmup_steps": warmup, "total_steps": total, "points": points}
    out_path.write_text(json.dumps(out, indent=1))
    plot(points, warmup, args.nlimb_dir / "generalization.png")


def plot(points: list[dict], warmup: int | None, path: Path) -> None:
    """Relative reward against training steps, the distribution's first update dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot([p["env_steps"] for p in points], [p["relative_reward"] for p in points], "o-")
    if warmup:
        ax.axvline(warmup, ls="--", c="gray", label="design distribution starts updating")
        ax.legend(loc="best", fontsize=8)
    ax.axhline(1.0, c="k", lw=0.5)
    ax.set_xlabel("N-LIMB env steps")
    ax.set_ylabel("universal / own controllers' return")
    ax.set_title("Universal controller on uniformly sampled designs")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
