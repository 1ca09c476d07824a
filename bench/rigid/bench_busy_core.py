"""Training throughput with one core busy elsewhere: does coopt's automatic thread count avoid the busy core?

Trains the default PPO controller on 8 copies of the default Hopper (MuJoCo) for a fixed number of
env steps and reports env steps/s from the run's own metrics, in three settings: idle machine with
coopt's automatic thread count, one core kept busy by another process with the automatic count, and
one core busy with torch/BLAS forced to 2 threads (torch's own default on a 2-core machine).

    OMP_NUM_THREADS=1 python bench/rigid/bench_busy_core.py --steps 32768
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from coopt_core.config import compose_run_config
from coopt_core.runner import Run


def throughput(steps: int, threads: str, out: Path) -> float:
    cfg = compose_run_config(["+space=hopper", "+sim=mujoco", "+algorithm=fixed_design", "budget=smoke",
                              "progress=false", f"threads={threads}", f"algorithm.total_steps={steps}",
                              "algorithm.steps_per_iter=4096", "algorithm.eval_episodes=1"])
    Run(cfg, out).execute()
    recs = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    first, last = recs[0], recs[-1]  # skip the first iteration (building, warm-up)
    return (last["env_steps"] - first["env_steps"]) / (last["wall_time"] - first["wall_time"])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=32768)
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp())
    results = {"idle, auto threads": throughput(args.steps, "null", tmp / "idle")}
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(1.0)
        results["one core busy, auto threads"] = throughput(args.steps, "null", tmp / "busy_auto")
        results["one core busy, 2 threads forced"] = throughput(args.steps, "2", tmp / "busy_two")
    finally:
        spinner.kill()
    idle = results["idle, auto threads"]
    for name, rate in results.items():
        print(f"{name:34s} {rate:8.0f} env steps/s  ({rate / idle:.0%} of idle)")


if __name__ == "__main__":
    main()
