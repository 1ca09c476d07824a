"""Batch snapshots of the ``mujoco`` simulator: a restored batch steps on bit for bit, whatever its cut."""

from __future__ import annotations

import numpy as np
import pytest
from coopt_mujoco.simulator import MujocoSimulator
from coopt_roboschool.spaces import AntSpace
from coopt_robot.locomotion import LocomotionTask

from coopt_core.checkpoint import load_tensors, save_tensors
from coopt_core.errors import ConfigError, CooptError

STEPS_BEFORE, STEPS_AFTER = 7, 10
"""Steps before the snapshot and after it: 12-step episodes end and restart on both sides of it."""


def named(obj, name):
    obj.name = name
    return obj


@pytest.fixture(scope="module")
def problem():
    space = named(AntSpace(), "ant")
    designs = space.sample(3, np.random.default_rng(3)) + [space.default()]
    return space, designs, named(LocomotionTask(max_steps=12), "locomotion")


def make(problem, executor: str, workers: int):
    space, designs, task = problem
    return named(MujocoSimulator(workers=workers, executor=executor), "mujoco").make_batch(space, designs, task, seed=1)


def trajectory(batch, actions):
    out = []
    for a in actions:
        st = batch.step(a)
        out.append((st.obs, st.reward, st.terminated, st.truncated, st.final_obs,
                    [(e.index, e.ret, e.length, e.unstable) for e in st.episodes]))
    return out


def assert_same(got, expected) -> None:
    for t, (g, e) in enumerate(zip(got, expected)):
        for name, a, b in zip(("obs", "reward", "terminated", "truncated", "final_obs"), g[:5], e[:5]):
            np.testing.assert_array_equal(a, b, err_msg=f"{name} at step {t} after the restore")
        assert g[5] == e[5], f"episodes at step {t} after the restore"


def snapshot_and_continue(batch, tmp_path):
    """Step the batch, snapshot it through a checkpoint file, and record what it does next."""
    rng = np.random.default_rng(0)
    batch.reset()
    for _ in range(STEPS_BEFORE):
        batch.step(rng.uniform(-1, 1, (batch.num_envs, batch.act_dim)))
    save_tensors(tmp_path / "snapshot.pt", batch.snapshot())
    actions = rng.uniform(-1, 1, (STEPS_AFTER, batch.num_envs, batch.act_dim))
    expected = trajectory(batch, actions)
    batch.close()
    return load_tensors(tmp_path / "snapshot.pt"), actions, expected


@pytest.mark.parametrize(("before", "after"), [
    (("inline", 1), ("inline", 1)),
    (("inline", 1), ("process", 3)),  # another executor, cut into three shards
    (("process", 2), ("inline", 1)),
    (("rollout", 3), ("rollout", 3)),  # mujoco.rollout jobs and robots stepped in place
    (("rollout", 1), ("inline", 1)),
], ids=lambda x: f"{x[0]}{x[1]}")
def test_a_restored_batch_continues_bit_for_bit(problem, tmp_path, before, after) -> None:
    snapshot, actions, expected = snapshot_and_continue(make(problem, *before), tmp_path)
    assert sum(len(step[5]) for step in expected) == 4  # every design's episode ended after the snapshot
    batch = make(problem, *after)
    try:
        batch.restore(snapshot)
        assert_same(trajectory(batch, actions), expected)
    finally:
        batch.close()


def test_a_snapshot_of_other_designs_or_a_damaged_one_is_refused_in_words(problem, tmp_path) -> None:
    snapshot, _, _ = snapshot_and_continue(make(problem, "inline", 1), tmp_path)
    space, designs, task = problem
    sim = named(MujocoSimulator(workers=1, executor="inline"), "mujoco")
    smaller = sim.make_batch(space, designs[:3], task, seed=1)
    with pytest.raises(ConfigError, match="holds 4 designs' episodes; this batch has 3 designs"):
        smaller.restore(snapshot)
    smaller.close()
    damaged = {**snapshot, "designs": [{**d, "engine": {**d["engine"], "robot": {}}} for d in snapshot["designs"]]}
    batch = make(problem, "process", 2)
    try:
        with pytest.raises(CooptError, match="lacks 'data'"):  # found in a worker process
            batch.restore(damaged)
        with pytest.raises(ConfigError, match="a dict of format 1"):
            batch.restore([1, 2])
    finally:
        batch.close()


RAY_SCRIPT = """
import os
import signal
import time

import numpy as np
import ray
from coopt_core.registry import get_registry
import coopt_core.ray_executor as rx

reg = get_registry()
space, task = reg.create("space", "ant"), reg.create("task", "locomotion", {"max_steps": 12})
designs = space.sample(4, np.random.default_rng(3))

def exited(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True

def batch(executor, workers):
    return reg.create("sim", "mujoco", {"executor": executor, "workers": workers}).make_batch(space, designs, task,
                                                                                            seed=1)

rng = np.random.default_rng(0)
b = batch("inline", 1)
b.reset()
for _ in range(7):
    b.step(rng.uniform(-1, 1, (4, b.act_dim)))
snapshot = b.snapshot()
actions = rng.uniform(-1, 1, (10, 4, b.act_dim))
expected = [b.step(a).obs for a in actions]
b.close()
rx.configure(num_cpus=0.5)
r = batch("ray", 2)
r.restore(snapshot)
got = []
for t, a in enumerate(actions):
    if t == 4:  # a lost worker: rebuilt from the restored snapshot and the steps since
        pid = ray.get(r.executor.actors[1].ping.remote())
        os.kill(pid, signal.SIGKILL)  # the process itself: a killed actor's process may serve on a while
        while not exited(pid):
            time.sleep(0.01)
    got.append(r.step(a).obs)
assert r.executor.rebuilt == 1, f"rebuilt {r.executor.rebuilt} shards, not 1"
assert all(np.array_equal(g, e) for g, e in zip(got, expected)), "a rebuilt worker left the restored episodes"
r.close()
rx.shutdown()
print("ok")
"""


def test_a_lost_ray_worker_is_rebuilt_from_the_restored_snapshot() -> None:
    import os
    import shutil
    import subprocess
    import sys
    import tempfile

    if subprocess.run([sys.executable, "-c", "import ray"], capture_output=True).returncode != 0:
        pytest.skip("needs Ray (pip install 'coopt-core[ray]')")
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode:
        pytest.skip("needs a private network namespace for Ray (unshare -n, as root)")
    ray_tmp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths are length-limited
    env = {**os.environ, "OMP_NUM_THREADS": "1", "RAY_USAGE_STATS_ENABLED": "0", "RAY_TMPDIR": ray_tmp}
    cmd = ["unshare", "-n", "bash", "-c", f"ip link set lo up && exec {sys.executable} -c \"$0\"", RAY_SCRIPT]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=400, env=env)
    finally:
        shutil.rmtree(ray_tmp, ignore_errors=True)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stdout[-3000:] + proc.stderr[-3000:]
