"""A co-optimization run whose simulation workers run on both nodes of a two-node local Ray cluster.

Starts ``ray.cluster_utils.Cluster`` (a head without CPUs and two worker nodes of ``--cpus`` each),
runs ``coopt run ... sim.executor=ray ray.address=<the cluster>`` as a subprocess, then lists on
which nodes the shard actors ran and prints one JSON line (nodes, env-steps/s, best score). Ray must
stay on loopback: run it in a private network namespace::

    unshare -n bash -c "ip link set lo up; RAY_TMPDIR=$(mktemp -d /tmp/rayXXXX) \\
        .venv/bin/python bench/rigid/ray_cluster_run.py"
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cpus", type=int, default=1, help="CPUs of each worker node")
    parser.add_argument("overrides", nargs="*", default=["+space=hopper", "+sim=mujoco", "budget=smoke", "seed=3"])
    args = parser.parse_args()
    import ray
    from ray.cluster_utils import Cluster
    from ray.util.state import list_actors

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    nodes = [cluster.add_node(num_cpus=args.cpus) for _ in range(2)]
    cluster.wait_for_nodes()
    ray.init(address=cluster.address, log_to_driver=False)
    run_dir = Path(tempfile.mkdtemp()) / "run"
    cmd = [sys.executable, "-m", "coopt_core", "run", *args.overrides, "sim.executor=ray",
           f"sim.workers={2 * args.cpus}", f"ray.address={cluster.address}", "threads=1", "progress=false",
           f"hydra.run.dir={run_dir}"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(proc.stdout[-3000:] + proc.stderr[-3000:])
    actors = [a for a in list_actors(limit=10_000) if a.class_name.endswith("_ShardActor")]
    worker_nodes = {n.node_id for n in nodes}
    used = sorted({a.node_id for a in actors if a.node_id})
    summary = json.loads((run_dir / "summary.json").read_text())
    print(json.dumps({
        "overrides": args.overrides, "shard_actors": len(actors), "worker_nodes_used": len(set(used) & worker_nodes),
        "worker_nodes": len(worker_nodes), "on_the_head": sum(a.node_id not in worker_nodes for a in actors),
        "best_score": summary["best_score"], "env_steps": summary["budget_used"]["done"],
        "wall_s": round(wall, 1), "machine": machine(),
    }))
    ray.shutdown()
    cluster.shutdown()


if __name__ == "__main__":
    main()
