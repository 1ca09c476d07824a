"""Tables 2.1 and 2.2 of the thesis at a CPU-scale budget, through the real runner.

    python bench/beacons/tables.py table21 --map ../shared/maps/map1.txt --out bench_out/t21_map1
    python bench/beacons/tables.py table21 --map office --out bench_out/t21_office
    python bench/beacons/tables.py table22 --map ../shared/maps/map1.txt --out bench_out/t22
    python bench/beacons/tables.py lambda --map ../shared/maps/map1.txt --out bench_out/lam   # figure 2.4

Every run uses ``budget=default`` plus ``--set`` overrides (e.g. ``--set algorithm.iterations=3000``);
the markdown table is printed and written to ``<out>/table.md``, each run's directory kept under ``<out>``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import fmt_row, run  # noqa: E402

LOW_LAMBDA, HIGH_LAMBDA = 0.02, 0.2
HEADER = ("| allocation | inference | beacons | RMSE | worst-case RMSE | fail 0.1 | fail 0.2 |\n"
          "|---|---|---|---|---|---|---|")


def base(map_spec: str, extra: list[str]) -> list[str]:
    return ["+space=beacon_grid", "progress=false", f"space.map={map_spec}", *extra]


def table21(args: argparse.Namespace) -> list[str]:
    out = Path(args.out)
    lines = [HEADER]
    knn_rows, net_rows = [], []
    for style, letter in (("dense", "A"), ("sparse", "B")):
        r = run(f"handcrafted_{letter}", base(args.map, ["+algorithm=fixed_allocation", f"algorithm.allocation={style}",
                                                          "algorithm.knn=true", *args.set]), out)
        knn_rows.append(fmt_row(f"handcrafted {letter} ({style})", f"kNN (k={r['knn']['k']})", r["knn"]))
        net_rows.append(fmt_row(f"handcrafted {letter} ({style})", "network", r["network"]))
    lines += knn_rows + net_rows
    fixed = "distribution.lam_schedule=fixed"
    for label, ov in ((f"learned, low fixed λ={LOW_LAMBDA}", [fixed, f"distribution.lam={LOW_LAMBDA}"]),
                      (f"learned, high fixed λ={HIGH_LAMBDA}", [fixed, f"distribution.lam={HIGH_LAMBDA}"]),
                      ("learned, annealed λ", ["distribution.lam_schedule=annealed", "algorithm.knn=true"])):
        key = label.split(",")[1].strip().split("=")[0].replace(" ", "_").replace("λ", "lambda")
        r = run(f"learned_{key}", base(args.map, [*ov, *args.set]), out)
        lines.append(fmt_row(label, "network", r["network"]))
        if "knn" in r:
            lines.append(fmt_row(label, f"kNN (k={r['knn']['k']})", r["knn"]))
    return lines


def table22(args: argparse.Namespace) -> list[str]:
    out = Path(args.out)
    lines = ["| scenario | beacons | RMSE | worst-case RMSE |", "|---|---|---|---|"]
    fixed = ["distribution.lam_schedule=fixed", f"distribution.lam={HIGH_LAMBDA}"]
    for label, ov in (("original", []), ("low attenuation (β = e^-0.2)", ["sim.wall_attenuation=0.2"]),
                      ("high noise (σ² = 2.5e-4)", ["sim.noise_var=2.5e-4"]),
                      ("fewer channels (4)", ["space.channels=4"]), ("more channels (16)", ["space.channels=16"])):
        if label == "original" and args.original:
            r = json.loads(Path(args.original).read_text())
        else:
            r = run(label.split(" (")[0].replace(" ", "_"), base(args.map, [*fixed, *ov, *args.set]), out)
        m = r["network"]
        lines.append(f"| {label} | {int(m['beacons'])} | {m['rmse']:.4f} | {m['worst_rmse']:.4f} |")
    return lines


def lambda_sweep(args: argparse.Namespace) -> list[str]:
    out = Path(args.out)
    lams = [float(x) for x in args.lams.split(",")]
    rows = []
    for lam in lams:
        over = ["distribution.lam_schedule=fixed", f"distribution.lam={lam}", *args.set]
        r = run(f"lam_{lam:g}", base(args.map, over), out)
        rows.append((lam, r["network"]["rmse"], r["network"]["beacons"]))
    ann = None
    if args.annealed:
        ann = json.loads(Path(args.annealed).read_text())["network"]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax1 = plt.subplots(figsize=(6, 3.6))
    ax2 = ax1.twinx()
    ax1.plot([r[0] for r in rows], [r[1] for r in rows], "o-", color="tab:blue", label="RMSE")
    ax2.plot([r[0] for r in rows], [r[2] for r in rows], "s-", color="tab:orange", label="beacons")
    if ann is not None:
        ax1.axhline(ann["rmse"], color="tab:blue", ls="--", lw=1)
        ax2.axhline(ann["beacons"], color="tab:orange", ls="--", lw=1)
    ax1.set_xlabel("λ (fixed)")
    ax1.set_ylabel("RMSE", color="tab:blue")
    ax2.set_ylabel("beacons placed", color="tab:orange")
    ax1.set_title("Effect of regularisation (dashed: annealed λ)")
    fig.tight_layout()
    fig.savefig(out / "lambda_sweep.png", dpi=120)
    lines = ["| λ | beacons | RMSE |", "|---|---|---|"]
    lines += [f"| {lam:g} | {int(b)} | {rmse:.4f} |" for lam, rmse, b in rows]
    if ann is not None:
        lines.append(f"| annealed | {int(ann['beacons'])} | {ann['rmse']:.4f} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("which", choices=["table21", "table22", "lambda"])
    ap.add_argument("--map", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[], help="extra override, repeatable")
    ap.add_argument("--original", default="", help="table22: row.json of an existing high-λ run to reuse")
    ap.add_argument("--annealed", default="", help="lambda: row.json of an annealed run for the dashed line")
    ap.add_argument("--lams", default="0,0.05,0.1,0.2")
    args = ap.parse_args()
    Path(args.out).mkdir(parents=True, exist_ok=True)
    lines = {"table21": table21, "table22": table22, "lambda": lambda_sweep}[args.which](args)
    text = "\n".join(lines) + "\n"
    (Path(args.out) / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
