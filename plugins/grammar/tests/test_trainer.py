"""The nlimb_ppo trainer: fixed padding over mixed designs, and an end-to-end smoke run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("coopt_rl")
pytest.importorskip("coopt_mujoco")


def _mujoco_batch(space, designs):
    from coopt_core.registry import Registry

    reg = Registry()
    sim = reg.components["sim"]["mujoco"].factory(executor="inline")
    sim.name = "mujoco"
    task = reg.components["task"]["locomotion"].factory(max_steps=50)
    task.name = "locomotion"
    return sim.make_batch(space, designs, task, seed=0)


def test_padded_batch_has_the_space_bounds():
    from coopt_grammar.space import HexapodGrammarSpace
    from coopt_grammar.trainer import PaddedBatchEnv

    space = HexapodGrammarSpace()
    space.name = "hexapod_grammar"
    obs_dim, act_dim = space.padded_sizes()
    designs = space.sample(4, np.random.default_rng(0))
    inner = _mujoco_batch(space, designs)
    env = PaddedBatchEnv(inner, obs_dim, act_dim)
    try:
        obs = env.reset(seed=0)
        assert obs.shape == (4, obs_dim) and env.act_dim == act_dim
        assert np.array_equal(env.obs_mask[:, : inner.obs_dim], inner.obs_mask)
        assert not env.obs_mask[:, inner.obs_dim:].any() and not env.act_mask[:, inner.act_dim:].any()
        for i, d in enumerate(designs):
            assert env.act_mask[i].sum() == space.robot(d).num_actuators
        st = env.step(np.random.default_rng(1).uniform(-1, 1, (4, act_dim)))
        assert st.obs.shape == (4, obs_dim) and np.all(st.obs[~env.obs_mask] == 0)
    finally:
        env.close()


def test_coopt_run_smoke(tmp_path: Path):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "osmesa")}
    coopt = str(Path(sys.executable).with_name("coopt"))
    # a level plane instead of the default 50 m height field keeps the smoke run short
    cmd = [coopt, "run", "+space=quadruped_grammar", "+sim=mujoco", "budget=smoke", "task.terrain=level"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    run_dir = next(tmp_path.glob("runs/*/*quadruped_grammar"))
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["trainer"] == "nlimb_ppo" and summary["distribution"] == "grammar_transformer"
    from coopt_grammar.space import QuadrupedGrammarSpace

    QuadrupedGrammarSpace().validate(summary["best_design"])
    assert (run_dir / "designs" / "best.xml").read_text().startswith("<mujoco")
