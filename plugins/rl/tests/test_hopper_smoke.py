"""End to end on the Roboschool Hopper (MuJoCo): the CLI's smoke co-optimization with ppo + gmm."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("coopt_roboschool")
pytest.importorskip("coopt_mujoco")


def test_hopper_smoke_coopt_with_ppo_and_gmm(tmp_path):
    run_dir = tmp_path / "run"
    exe = shutil.which("coopt") or str(Path(sys.executable).with_name("coopt"))
    cmd = [exe, "run", "+space=hopper", "+sim=mujoco", "+algorithm=coopt",
           "+trainer=ppo", "+distribution=gmm", "budget=smoke", "progress=false", f"hydra.run.dir={run_dir}"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "osmesa")}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["trainer"] == "ppo" and summary["distribution"] == "gmm"
    records = [json.loads(line) for line in Path(run_dir / "metrics.jsonl").read_text().splitlines()]
    assert all(len(r["design_mean"]) == 8 for r in records if "design_mean" in r)
    assert any(r.get("episodes", 0) > 0 for r in records)
    assert summary["best_score"] == summary["best_score"]  # a number, not NaN
