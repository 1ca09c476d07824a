"""Copy a benchmark suite's results into a folder small enough to commit.

Keeps the suite's leaderboard, ranks and learning curves (``coopt bench`` writes them into OUT) and,
for every run, what reproduces and documents it: ``config.yaml``, ``summary.json``, the fresh-episode
evaluations (``eval*.json``), the best design (``designs/best.json``, ``top_k.json`` and its picture),
figure 4.6's ``generalization.json``, the crawler's ``top_designs.json`` and the run's plots; never
checkpoints, TensorBoard files or logs::

    python bench/export_results.py runs/bench/thesis-cpu bench/results/thesis-cpu
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

SUITE_FILES = ("leaderboard.md", "leaderboard.csv", "runs.csv", "ranks.csv", "curves_*.png", "*/compare.md",
               "*/compare.csv", "*/compare.png")  # not report.html: it repeats these pictures in base64
RUN_FILES = ("config.yaml", "summary.json", "eval*.json", "designs/best.json", "designs/top_k.json",
             "designs/best.png", "plots/*.png", "*.png", "phase_sweep.json", "generalization.json",
             "top_designs.json")
MAX_FILE_BYTES = 2_000_000


def export(out: Path, dest: Path) -> list[Path]:
    """Copy the files of ``SUITE_FILES`` and, for every finished run below ``out``, ``RUN_FILES``."""
    copied = []

    def copy(path: Path) -> None:
        if path.is_file() and path.stat().st_size <= MAX_FILE_BYTES and ".multirun" not in path.parts:
            target = dest / path.relative_to(out)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, target)
            copied.append(target)

    for pattern in SUITE_FILES:
        for path in sorted(out.glob(pattern)):
            copy(path)
    for summary in sorted(out.rglob("summary.json")):
        run = summary.parent
        if ".multirun" in run.parts:
            continue
        for pattern in RUN_FILES:
            for path in sorted(run.glob(pattern)):
                copy(path)
    return copied


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", type=Path, help="the suite's output directory (coopt bench --out)")
    parser.add_argument("dest", type=Path, help="where the copy goes")
    args = parser.parse_args()
    copied = export(args.out.resolve(), args.dest)
    print(f"{len(copied)} files into {args.dest}")


if __name__ == "__main__":
    main()
