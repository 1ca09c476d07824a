"""Training speed at the paper's size: iterations/s and the share of the signal model + wall counting.

    python bench/beacons/speed.py [--map PATH] [--batch 1000] [--iters 5] [--threads 1]

One iteration = sample locations, relaxed signals (eq. 2.4-2.5 with softmax assignments over all
625 locations, walls counted on the fly), the paper's network (6 x 2 x 1024, batch-norm, max-pool 4)
forward, loss with the regulariser, backward, SGD step. Timers around each part; the signal model's
backward is timed in a separate pass through the same graph.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from coopt_beacons.geometry import count_crossings
from coopt_beacons.network import InferenceNet
from coopt_beacons.propagation import LocalizationTask, RFPropagation
from coopt_beacons.relaxation import SoftmaxRelaxation
from coopt_beacons.space import BeaconGridSpace

MAP1 = Path(__file__).resolve().parents[2].parent / "shared" / "maps" / "map1.txt"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--map", default=str(MAP1) if MAP1.is_file() else "office")
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--iters", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--alpha", type=float, default=1.0,
                    help="temperature (1 = start of training, all locations active)")
    ap.add_argument("--out", default="")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    space = BeaconGridSpace(args.map, channels=8)
    space.name = "beacon_grid"
    task = LocalizationTask()
    task.name = "localization"
    sim = RFPropagation()
    sim.name = "rf_propagation"
    model = sim.make_model(space, task)
    dist = SoftmaxRelaxation(space, lam=0.2)
    gen = torch.Generator().manual_seed(0)
    dist.reset_parameters(gen)
    net = InferenceNet(in_dim=8)  # the paper's size
    opt = torch.optim.SGD([{"params": net.parameters()}, {"params": [dist.w]}], lr=0.01, momentum=0.9)
    rows = []
    for it in range(args.iters + 1):
        t0 = time.perf_counter()
        locs = model.sample_locations(args.batch, gen)
        probs = dist.probs(alpha=args.alpha)
        signals = model(probs, locs, gen)
        t1 = time.perf_counter()
        pred = net(signals)
        loss = ((pred - locs) ** 2).sum(1).mean() + dist.regularizer(probs)
        t2 = time.perf_counter()
        opt.zero_grad()
        loss.backward()
        t3 = time.perf_counter()
        opt.step()
        t4 = time.perf_counter()
        # separately: wall counting alone, and the signal model's backward alone
        w0 = time.perf_counter()
        count_crossings(model.beacon_xy, locs, model.walls)
        w1 = time.perf_counter()
        probs2 = dist.probs(alpha=args.alpha)
        sig2 = model(probs2, locs, gen)
        b0 = time.perf_counter()
        sig2.backward(torch.ones_like(sig2))
        b1 = time.perf_counter()
        dist.w.grad = None
        if it == 0:
            continue  # warm-up
        rows.append({"signal_fwd": t1 - t0, "net_fwd": t2 - t1, "backward": t3 - t2, "opt": t4 - t3,
                     "walls": w1 - w0, "signal_bwd": b1 - b0})
    mean = {k: sum(r[k] for r in rows) / len(rows) for k in rows[0]}
    step = mean["signal_fwd"] + mean["net_fwd"] + mean["backward"] + mean["opt"]
    out = {
        "map": space.plan.name, "walls": int(model.walls.shape[0]), "locations": space.num_locations,
        "batch": args.batch, "threads": args.threads, "alpha": args.alpha, "iterations_timed": len(rows),
        "step_s": step, "iterations_per_s": 1.0 / step,
        "signal_fwd_s": mean["signal_fwd"], "walls_s": mean["walls"], "signal_bwd_s": mean["signal_bwd"],
        "network_s": mean["net_fwd"] + mean["backward"] - mean["signal_bwd"] + mean["opt"],
        "signal_share": (mean["signal_fwd"] + mean["signal_bwd"]) / step,
        "walls_share": mean["walls"] / step,
    }
    print(json.dumps(out, indent=2))
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
