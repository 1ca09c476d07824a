"""Sweeps through Hydra's own launchers: basic, submitit (local), Ray (a local cluster); then ``coopt compare``.

The Ray launcher test runs in a private network namespace (``unshare -n``, loopback only).
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
import tempfile

import pytest

SMOKE = ["+space=pendulum_arm", "budget=smoke", "progress=false", "threads=1", "seed=0,1"]


def _finished_runs(sweep) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(sweep.glob("*/summary.json"))]


def _check_sweep(cli, sweep) -> None:
    runs = _finished_runs(sweep)
    assert len(runs) == 2 and {r["seed"] for r in runs} == {0, 1}, runs
    res = cli("compare", str(sweep))
    assert res.returncode == 0, res.stderr[-2000:]
    assert "pendulum_arm" in res.stdout and "| 2 |" in res.stdout, res.stdout


def test_a_sweep_runs_on_the_basic_launcher(cli) -> None:
    res = cli("run", "-m", *SMOKE, "hydra/launcher=basic", "hydra.sweep.dir=sweep")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    _check_sweep(cli, cli.cwd / "sweep")


@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_submitit_launcher") is None,
                    reason="needs hydra-submitit-launcher (pip install 'coopt-core[cluster]')")
def test_a_sweep_runs_on_submitit_local(cli) -> None:
    res = cli("run", "-m", *SMOKE, "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5",
              "hydra.sweep.dir=sweep", timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    _check_sweep(cli, cli.cwd / "sweep")


def _private_network() -> bool:
    return shutil.which("unshare") is not None and subprocess.run(["unshare", "-n", "true"]).returncode == 0


@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is None or not _private_network(),
                    reason="needs hydra-ray-launcher (pip install 'coopt-core[cluster]') and unshare -n (root)")
def test_a_sweep_runs_on_the_ray_launcher_on_a_local_cluster(cli) -> None:
    args = ["run", "-m", *SMOKE, "hydra/launcher=ray", "hydra.launcher.ray.init.address=local",
            "+hydra.launcher.ray.init.num_cpus=2", "hydra.sweep.dir=sweep"]
    cmd = ["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$0" "$@"', sys.executable, "-m",
           "coopt_core", *args]
    ray_tmp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # a Ray of its own (short: socket paths are limited)
    env = {**cli.env, "RAY_USAGE_STATS_ENABLED": "0", "RAY_TMPDIR": ray_tmp}
    try:
        res = subprocess.run(cmd, cwd=cli.cwd, env=env, capture_output=True, text=True, timeout=400)
    finally:
        shutil.rmtree(ray_tmp, ignore_errors=True)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    _check_sweep(cli, cli.cwd / "sweep")
