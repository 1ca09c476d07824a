"""The thesis's figure 3.3 for one run: sampled-design returns over training (a 2-D histogram) and
each design parameter's mean +- std under the GMM over training.

    python bench/rl/plot_training.py runs/<date>/<time>_<space> [--out fig.png]

Reads ``metrics.jsonl`` (``sampled_returns``, ``design_mean``, ``design_std`` and ``env_steps`` are
written by the ``coopt`` algorithm with the ``gmm`` distribution).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    recs = [json.loads(line) for line in (args.run_dir / "metrics.jsonl").read_text().splitlines() if line.strip()]
    xs, rs = [], []
    for rec in recs:
        for r in rec.get("sampled_returns") or []:
            if r is not None:
                xs.append(rec.get("env_steps", 0))
                rs.append(r)
    params = [(rec["env_steps"], rec["design_mean"], rec["design_std"]) for rec in recs if "design_mean" in rec]
    names = None
    best = args.run_dir / "designs" / "best.json"
    if best.exists():  # parameter names: the keys of a box design's JSON
        data = json.loads(best.read_text())
        data = data.get("design", data) if isinstance(data, dict) else data
        names = list(data) if isinstance(data, dict) else None
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    if rs:
        ax1.hist2d(xs, rs, bins=[min(60, max(5, len(set(xs)))), 30], cmap="viridis")
    ax1.set_ylabel("return of sampled designs")
    if params:
        steps = np.array([p[0] for p in params])
        mean, std = np.array([p[1] for p in params]), np.array([p[2] for p in params])
        for j in range(mean.shape[1]):
            label = names[j] if names is not None and j < len(names) else f"p{j}"
            line, = ax2.plot(steps, mean[:, j], label=label)
            ax2.fill_between(steps, mean[:, j] - std[:, j], mean[:, j] + std[:, j], color=line.get_color(), alpha=0.15)
        ax2.legend(fontsize=6, ncol=4)
    ax2.set_ylabel("design parameter (mean +- std)")
    ax2.set_xlabel("env steps")
    fig.tight_layout()
    out = args.out or args.run_dir / "plots" / "design_training.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    print(out)


if __name__ == "__main__":
    main()
