"""The ``ray`` executor: bit-identical batches, lost workers rebuilt, a clear error without Ray.

Ray binds to the machine's network interface; every test that starts Ray runs its script in a private
network namespace (``unshare -n``, loopback only), bounded in time.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import textwrap

import pytest

pytest.importorskip("coopt_mujoco")

HAVE_RAY = subprocess.run([sys.executable, "-c", "import ray"], capture_output=True).returncode == 0


def _private_network_available() -> bool:
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return False
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True)
    return probe.returncode == 0


needs_ray = pytest.mark.skipif(not HAVE_RAY or not _private_network_available(),
                               reason="needs Ray (pip install 'coopt-core[ray]') and a private network namespace "
                                      "(unshare -n, as root)")


def run_isolated(script: str, timeout: float = 400) -> str:
    """Run a Python script in a private network namespace with a Ray temp dir of its own (Ray finds
    clusters through files there); return its stdout (fail on a non-zero exit)."""
    ray_tmp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths are length-limited
    env = {**os.environ, "OMP_NUM_THREADS": "1", "RAY_DEDUP_LOGS": "0", "RAY_USAGE_STATS_ENABLED": "0",
           "RAY_TMPDIR": ray_tmp}
    cmd = ["unshare", "-n", "bash", "-c", f"ip link set lo up && exec {sys.executable} -c \"$0\"",
           textwrap.dedent(script)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    finally:
        shutil.rmtree(ray_tmp, ignore_errors=True)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout


BATCH = """
import numpy as np
from coopt_core.registry import get_registry

reg = get_registry()
space = reg.create("space", "ant")
task = reg.create("task", "locomotion", {"max_steps": 40})
designs = space.sample(5, np.random.default_rng(0))

def trace(executor, workers, steps=100, hook=None):
    sim = reg.create("sim", "mujoco", {"executor": executor, "workers": workers})
    batch = sim.make_batch(space, designs, task, seed=3)
    rng = np.random.default_rng(1)
    out, episodes = [batch.reset()], []
    for t in range(steps):
        if hook is not None:
            hook(t, batch)
        st = batch.step(rng.uniform(-1, 1, (len(designs), batch.act_dim)))
        out += [st.obs, st.reward, st.final_obs]
        episodes += [(e.index, e.ret, e.length, e.unstable) for e in st.episodes]
    out.append(batch.reset(seed=11))
    rebuilt = getattr(batch.executor, "rebuilt", 0)
    batch.close()
    return out, episodes, rebuilt

def same(a, b):
    return len(a[0]) == len(b[0]) and all(np.array_equal(x, y) for x, y in zip(a[0], b[0])) and a[1] == b[1]
"""


@needs_ray
def test_ray_batches_are_bit_identical_to_inline_and_process() -> None:
    out = run_isolated(BATCH + """
inline = trace("inline", 1)
assert inline[1], "the trace crosses episode ends"
for executor, workers in (("process", 2), ("ray", 2)):
    assert same(inline, trace(executor, workers)), executor
import coopt_core.ray_executor as rx
rx.configure(channel="actor")  # Ray actor calls instead of direct connections: the same numbers
assert same(inline, trace("ray", 2))
rx.configure(num_cpus=0.5)  # three shards on two CPUs
assert same(inline, trace("ray", 3))
rx.configure(num_cpus=1)
sim = reg.create("sim", "mujoco", {"executor": "ray", "workers": 2})
holding = sim.make_batch(space, designs, task, seed=3)  # holds both CPUs, as a training batch does
assert holding.executor.direct, "ray.channel=auto sends steps over direct connections"
assert same(inline, trace("ray", 2))  # a second batch (an evaluation) shares them
holding.close()
for _ in range(2):  # a batch made right after another closed reserves CPUs of its own, not shared ones
    again = sim.make_batch(space, designs, task, seed=3)
    assert again.executor.held_cpus == 2, again.executor.held_cpus
    again.close()
rx.configure(num_cpus=1, rebuild_timeout_s=3)
try:
    trace("ray", 3)
except Exception as exc:
    assert "cannot place 3 shard workers" in str(exc), exc
else:
    raise AssertionError("three 1-CPU shards on two CPUs were placed")
rx.shutdown()
print("ok")
""")
    assert out.strip().endswith("ok")


@needs_ray
def test_a_lost_node_is_rebuilt_and_the_batch_ends_as_an_undisturbed_one() -> None:
    out = run_isolated(BATCH + """
import ray
from ray.cluster_utils import Cluster
import coopt_core.ray_executor as rx

cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
nodes = [cluster.add_node(num_cpus=1) for _ in range(2)]
cluster.wait_for_nodes()
ray.init(address=cluster.address, log_to_driver=False)
rx.configure(address=cluster.address, rebuild_timeout_s=60)
undisturbed = trace("ray", 2)

from ray.util.state import list_actors

def actor_node(actor_id):
    import time
    for _ in range(200):  # Ray's state API lists a new actor a moment after it starts
        hosts = [a.node_id for a in list_actors(filters=[("actor_id", "=", actor_id)]) if a.node_id]
        if hosts:
            return hosts[0]
        time.sleep(0.1)
    raise AssertionError(f"Ray's state API never listed actor {actor_id}")

def lose_a_node(t, batch):
    if t == 60:  # mid-episode: the second episode of each design has started
        assert batch.executor.held_cpus == 2, "the shards reserve the CPUs of the worker nodes"
        host = actor_node(batch.executor.actors[0]._actor_id.hex())
        cluster.remove_node(next(n for n in cluster.worker_nodes if n.node_id == host))
        cluster.add_node(num_cpus=1)  # the cluster heals; the shard may also go to the other node

disturbed = trace("ray", 2, hook=lose_a_node)
assert disturbed[2] >= 1, "a shard was rebuilt"
assert same(undisturbed, disturbed)

def lose_every_node(t, batch):
    if t == 10:
        for node in list(cluster.worker_nodes):
            cluster.remove_node(node)

rx.configure(address=cluster.address, rebuild_timeout_s=20)
try:
    trace("ray", 2, steps=300, hook=lose_every_node)  # time for the nodes to die while it steps
except rx.WorkerLostError as exc:
    assert "coopt resume" in str(exc), exc
    print("stopped:", exc)
else:
    raise AssertionError("no live node, but the batch went on")
ray.shutdown()
cluster.shutdown()
print("ok")
""")
    assert "stopped:" in out and out.strip().endswith("ok")


@needs_ray
def test_a_stalled_worker_is_rebuilt_and_a_slow_one_is_waited_for() -> None:
    out = run_isolated(BATCH + """
import os, signal
import ray
import coopt_core.ray_executor as rx

inline = trace("inline", 1)
rx._STALL_CHECK_S = 0.0002  # almost every step outlasts it: the actors answer Ray's ping, and are waited for
slow = trace("ray", 2)
assert slow[2] == 0 and same(inline, slow), slow[2]

rx._STALL_CHECK_S, rx._PING_TIMEOUT_S = 0.5, 5.0  # a live actor answers within 5 s, even on a loaded machine
def stall(t, batch):  # the actor's process stops answering, as on a frozen node
    if t == 30:
        os.kill(ray.get(batch.executor.actors[1].ping.remote()), signal.SIGSTOP)

stalled = trace("ray", 2, hook=stall)
assert stalled[2] == 1, stalled[2]
assert same(inline, stalled)
ray.shutdown()
print("ok")
""")
    assert out.strip().endswith("ok")


@pytest.mark.skipif(not HAVE_RAY, reason="needs Ray (pip install 'coopt-core[ray]')")
def test_an_actor_on_an_ipv6_node_offers_no_direct_connection(monkeypatch) -> None:
    """multiprocessing.connection listens on IPv4 only: such an actor leaves the run to Ray actor calls."""
    import ray

    from coopt_core.ray_executor import _ShardActor

    class Worker:
        def close(self) -> None:
            pass

    monkeypatch.setattr(ray.util, "get_node_ip_address", lambda: "fe80::1")
    actor = _ShardActor(Worker)
    assert actor.open_channel(b"key") is None and actor.channel is None
    actor.close()


def test_naming_ray_without_it_installed_says_how_to_install_it() -> None:
    script = """
import sys
sys.modules["ray"] = None  # as if Ray were not installed
from coopt_core.errors import ConfigError
from coopt_core.executor import executor_for
try:
    executor_for("ray")
except ConfigError as exc:
    print(exc)
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert "pip install 'coopt-core[ray]'" in proc.stdout, proc.stdout + proc.stderr


@needs_ray
def test_a_run_on_ray_ends_bit_identical_to_one_on_processes(tmp_path) -> None:
    out = run_isolated(f"""
import json, subprocess, sys
base = [sys.executable, "-m", "coopt_core", "run", "+space=hopper", "+sim=mujoco", "budget=smoke", "seed=3",
        "sim.workers=2", "threads=1", "progress=false"]
records = {{}}
for executor in ("process", "ray"):
    run_dir = "{tmp_path}/" + executor
    proc = subprocess.run(base + ["sim.executor=" + executor, "hydra.run.dir=" + run_dir], capture_output=True,
                          text=True, timeout=400)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = [json.loads(line) for line in open(run_dir + "/metrics.jsonl")]
    keep = lambda r: {{k: v for k, v in r.items() if "time" not in k and not k.endswith(("_s", "per_s", "frac"))}}
    records[executor] = ([keep(r) for r in rows], json.load(open(run_dir + "/summary.json"))["best_score"])
assert records["process"] == records["ray"], records
print("ok")
""", timeout=900)
    assert out.strip().endswith("ok")


@needs_ray
def test_ray_batches_of_pybullet_and_soft_fem_are_bit_identical_to_inline() -> None:
    pytest.importorskip("coopt_pybullet")
    pytest.importorskip("coopt_soft_fem")
    out = run_isolated("""
import numpy as np
from coopt_core.registry import get_registry

reg = get_registry()

def same_on_ray(simname, simargs, spacename, taskname, taskargs, n, steps):
    space = reg.create("space", spacename)
    task = reg.create("task", taskname, taskargs)
    designs = space.sample(n, np.random.default_rng(0))
    traces = []
    for executor, workers in (("inline", 1), ("ray", 2)):
        sim = reg.create("sim", simname, {**simargs, "executor": executor, "workers": workers})
        batch = sim.make_batch(space, designs, task, seed=3)
        rng = np.random.default_rng(1)
        obs, episodes = [batch.reset()], []
        for _ in range(steps):
            st = batch.step(rng.uniform(-1, 1, (n, batch.act_dim)))
            obs += [st.obs, st.reward]
            episodes += [(e.index, e.ret, e.length) for e in st.episodes]
        batch.close()
        traces.append((obs, episodes))
    (a, ea), (b, eb) = traces
    assert ea and ea == eb and all(np.array_equal(x, y) for x, y in zip(a, b)), simname

same_on_ray("pybullet", {}, "hopper", "locomotion", {"max_steps": 30}, 4, 70)
same_on_ray("soft_fem", {"control_period": 0.2}, "soft_crawler", "crawl", {"episode_seconds": 0.6}, 3, 7)
print("ok")
""")
    assert out.strip().endswith("ok")
