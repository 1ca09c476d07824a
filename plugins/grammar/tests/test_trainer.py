"""PPO on grammar spaces: padding to the bound the simulator declares, the morphology transformer, a smoke run."""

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


def _mujoco_and_task():
    from coopt_core.registry import Registry

    reg = Registry()
    sim = reg.components["sim"]["mujoco"].factory(executor="inline")
    sim.name = "mujoco"
    task = reg.components["task"]["locomotion"].factory(max_steps=50)
    task.name = "locomotion"
    return sim, task


def test_padded_batch_has_the_bound_the_simulator_declares():
    from coopt_grammar.space import HexapodGrammarSpace

    from coopt_core.batch import PaddedBatchEnv

    space = HexapodGrammarSpace()
    space.name = "hexapod_grammar"
    sim, task = _mujoco_and_task()
    obs_dim, act_dim = sim.padded_sizes(space, task)
    assert (obs_dim, act_dim) == space.padded_sizes()  # no height scan, no design features appended
    designs = space.sample(4, np.random.default_rng(0))
    inner = sim.make_batch(space, designs, task, seed=0)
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


# Returns of the designs sampled in the two iterations of the smoke run below, as the trainer written
# for grammar spaces alone gave them before it was merged into 'ppo': the merge changed no number.
SMOKE_SAMPLED_RETURNS = [
    [80.55644034542728, 18.915757987170895, -10.297412480719805, 27.357756890933803, 21.24049577129215,
     29.241316090772376, 37.0413756578532, 41.60298779932592],
    [40.48808469971473, 43.40220067092819, 74.46355959275388, 2.261488742092182, 31.10818844332667,
     23.090804204885522, 21.394284010068784, 87.29335354852294],
]


def test_coopt_run_smoke_gives_the_returns_of_the_n_limb_trainer(tmp_path: Path):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "osmesa")}
    coopt = str(Path(sys.executable).with_name("coopt"))
    # a level plane instead of the default 50 m height field keeps the smoke run short; one thread
    # and the inline executor make the numbers independent of the machine's free cores
    cmd = [coopt, "run", "+space=quadruped_grammar", "+sim=mujoco", "budget=smoke", "task.terrain=level",
           "threads=1", "sim.executor=inline", "progress=false"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    run_dir = next(tmp_path.glob("runs/*/*quadruped_grammar"))
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["trainer"] == "ppo" and summary["controller"] == "morphology_transformer"
    assert summary["distribution"] == "grammar_transformer"
    from coopt_grammar.space import QuadrupedGrammarSpace

    QuadrupedGrammarSpace().validate(summary["best_design"])
    assert (run_dir / "designs" / "best" / "robot.xml").read_text().startswith("<mujoco")
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    np.testing.assert_allclose([r["sampled_returns"] for r in rows], SMOKE_SAMPLED_RETURNS, rtol=1e-9)


def test_height_scan_reaches_the_transformer_on_gaps():
    """On Gaps the task observes 140 terrain heights after the foot contacts; the policy reads exactly those."""
    import torch
    from coopt_grammar.space import HexapodGrammarSpace
    from coopt_grammar.task import NlimbLocomotionTask
    from coopt_grammar.transformer_policy import MorphologyTransformerPolicy, build_layout

    from coopt_core.batch import PaddedBatchEnv
    from coopt_core.registry import Registry

    task = NlimbLocomotionTask(terrain="gaps", max_steps=20, terrain_params={"seed": 1})
    assert task.params["height_scan"] and len(task.scan_points) == 140
    assert not NlimbLocomotionTask().params["height_scan"]  # Flat: off unless asked
    task.name = "nlimb_locomotion"
    space = HexapodGrammarSpace()
    space.name = "hexapod_grammar"
    designs = space.sample(3, np.random.default_rng(2))
    sim = Registry().components["sim"]["mujoco"].factory(executor="inline")
    sim.name = "mujoco"
    obs_dim = space.padded_sizes()[0] + 140
    assert sim.padded_sizes(space, task) == (obs_dim, space.max_actuators())
    env = PaddedBatchEnv(sim.make_batch(space, designs, task, seed=0), obs_dim, space.max_actuators())
    try:
        obs = env.reset(seed=0)
        st = env.step(np.zeros((3, space.max_actuators())))
    finally:
        env.close()
    pol = MorphologyTransformerPolicy("hexapod", obs_dim=obs_dim, act_dim=space.max_actuators(),
                                      feat_dim=space.feature_dim, d_model=32, embed=16, hidden=32, terrain_dim=140)
    batch = pol._batch(torch.tensor(st.obs), designs)
    for i, d in enumerate(designs):
        start = build_layout(space, d).obs_size
        assert env.obs_mask[i, : start + 140].all() and not env.obs_mask[i, start + 140:].any()
        # the robots spawn on the flat run-up before the first gap: every sample is ground minus torso height
        scan = batch["terrain"][i].numpy()
        np.testing.assert_allclose(scan, st.obs[i, start: start + 140])
        assert np.all(scan < -0.05) and np.ptp(scan) < 1e-6
    assert obs.shape == (3, obs_dim)


def test_terrain_dim_that_contradicts_the_task_is_a_user_error(tmp_path: Path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    coopt = str(Path(sys.executable).with_name("coopt"))
    cmd = [coopt, "run", "+space=quadruped_grammar", "+sim=mujoco", "budget=smoke", "controller.terrain_dim=5"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "terrain_dim=5" in proc.stderr and "observes 0 terrain heights" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_config_naming_the_retired_nlimb_ppo_says_what_replaced_it(tmp_path: Path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    coopt = str(Path(sys.executable).with_name("coopt"))
    cmd = [coopt, "run", "+space=quadruped_grammar", "+trainer=nlimb_ppo", "budget=smoke", "progress=false"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "merged into trainer 'ppo'" in proc.stderr and "+controller=mlp" in proc.stderr
    assert "Traceback" not in proc.stderr
