"""Beacon training iterations/s on a device: the ``end_to_end`` algorithm at the paper's size.

    python bench/beacons/bench_device.py --device cpu [--map PATH] [--batch 1000] [--iters 5] [--threads 1]
    python bench/beacons/bench_device.py --device cuda

The run is composed as ``coopt run +space=beacon_grid budget=paper device=DEVICE`` would compose it
(Map 1, 8 channels, the paper's network of 6 x 2 x 1024 with batch-norm and max-pool 4, 1,000
receiver locations per iteration, relaxed assignments over all 625 locations), and the iterations
are the algorithm's own: each reads its loss back to the host, so the time of a CUDA iteration is
complete. One chunk of ``--iters`` iterations warms up (CUDA kernels, allocator), the next is timed.
``bench/beacons/speed.py`` splits a CPU iteration into its parts (signal model, walls, network).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import torch

from coopt_core.config import compose_run_config
from coopt_core.errors import CooptError
from coopt_core.registry import get_registry
from coopt_core.runner import build_context

MAP1 = Path(__file__).resolve().parents[2].parent / "shared" / "maps" / "map1.txt"


def machine(device: torch.device) -> dict[str, object]:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    info = Path("/proc/cpuinfo")
    if info.is_file():
        cpu = next((line.split(":", 1)[1].strip() for line in info.read_text().splitlines()
                    if line.startswith("model name")), cpu)
    out: dict[str, object] = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "cores": os.cpu_count(),
                              "cpu": cpu, "torch": torch.__version__,
                              "load_average": [round(x, 2) for x in os.getloadavg()]}
    if device.type == "cuda":
        out["gpu"] = torch.cuda.get_device_name(device)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--device", default="cpu", help="auto, cpu, cuda or cuda:N")
    ap.add_argument("--map", default=str(MAP1) if MAP1.is_file() else "office")
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--iters", type=int, default=5, help="iterations warmed up, then timed")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="")
    args = ap.parse_args()
    registry = get_registry()
    cfg = compose_run_config(["+space=beacon_grid", "budget=paper", f"space.map={args.map}", "space.channels=8",
                              f"device={args.device}", f"threads={args.threads}",
                              f"algorithm.batch_size={args.batch}", f"algorithm.chunk={args.iters}"], registry)
    torch.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory() as run_dir:
        ctx = build_context(cfg, Path(run_dir), registry)
        algo = registry.create_from_config("algorithm", cfg.algorithm)
        algo.setup(ctx)
        algo.step(ctx)  # warm-up
        start = time.perf_counter()
        metrics = algo.step(ctx)
        wall = time.perf_counter() - start
    out = {
        "device": str(ctx.device), "map": ctx.space.plan.name, "locations": ctx.space.num_locations,  # type: ignore[attr-defined]
        "channels": int(cfg.space.channels), "network": f"{cfg.controller.blocks} x {cfg.controller.layers_per_block}"
        f" x {cfg.controller.width}", "batch": args.batch, "threads": args.threads, "iterations_timed": args.iters,
        "iterations_per_s": args.iters / wall, "loss": metrics["loss"], "machine": machine(ctx.device),
    }
    print(json.dumps(out, indent=2))
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    try:
        main()
    except CooptError as exc:  # e.g. --device cuda where torch sees no CUDA device
        raise SystemExit(f"bench_device: {exc}") from None
