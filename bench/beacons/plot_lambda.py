"""Figure 2.4 from finished table-2.1 runs: RMSE and beacons placed against lambda, annealed dashed.

    python bench/beacons/plot_lambda.py OUT.png RUNS_DIR [RUNS_DIR ...]

Reads ``RUNS_DIR/learned_*/row.json`` (and ``RUNS_DIR/lam_*/row.json`` of ``tables.py lambda``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def rows(run_dir: Path) -> tuple[list[tuple[float, float, int]], dict | None]:
    fixed, annealed = [], None
    for path in sorted(run_dir.glob("*/row.json")):
        row = json.loads(path.read_text())
        over = dict(o.split("=", 1) for o in row["overrides"] if "=" in o and not o.startswith("+"))
        if not path.parent.name.startswith(("learned", "lam_")):
            continue
        if over.get("distribution.lam_schedule") == "fixed":
            fixed.append((float(over["distribution.lam"]), row["network"]["rmse"], int(row["network"]["beacons"])))
        else:
            annealed = row["network"]
    return sorted(fixed), annealed


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out, dirs = Path(sys.argv[1]), [Path(d) for d in sys.argv[2:]]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
    for i, d in enumerate(dirs):
        fixed, ann = rows(d)
        color = f"C{i}"
        ax1.plot([f[0] for f in fixed], [f[1] for f in fixed], "o-", color=color, label=d.name)
        ax2.plot([f[0] for f in fixed], [f[2] for f in fixed], "s-", color=color, label=d.name)
        if ann is not None:
            ax1.axhline(ann["rmse"], color=color, ls="--", lw=1)
            ax2.axhline(ann["beacons"], color=color, ls="--", lw=1)
        for lam, rmse, n in fixed:
            print(f"{d.name}: lambda={lam:g} beacons={n} rmse={rmse:.4f}")
        if ann is not None:
            print(f"{d.name}: annealed beacons={int(ann['beacons'])} rmse={ann['rmse']:.4f}")
    ax1.set_xlabel("λ (fixed)")
    ax1.set_ylabel("RMSE")
    ax2.set_xlabel("λ (fixed)")
    ax2.set_ylabel("beacons placed")
    ax2.set_yscale("log")
    ax1.legend(fontsize=8)
    fig.suptitle("Effect of regularisation (dashed: annealed λ)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(out)


if __name__ == "__main__":
    main()
