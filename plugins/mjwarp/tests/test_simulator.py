"""The ``mjwarp`` simulator: grouping by structure, per-world fields, the registry, the CLI end to end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from coopt_mjwarp.locomotion import DeviceLocomotion
from coopt_mjwarp.shard import MjwarpShard
from coopt_mjwarp.worlds import per_world_fields
from coopt_roboschool.spaces import AntSpace, HopperSpace
from coopt_robot.locomotion import LocomotionTask

from coopt_core.errors import ConfigError
from coopt_core.testing import EpisodicSimulatorContract, PluginContract


class TestContractHopper(EpisodicSimulatorContract):
    def make_simulator(self):
        from coopt_mjwarp.simulator import MjwarpSimulator

        return MjwarpSimulator(device="cpu")

    def make_space(self):
        space = HopperSpace()
        space.name = "hopper"
        return space

    def make_task(self):
        task = LocomotionTask()
        task.name = "locomotion"
        return task


class TestPlugin(PluginContract):
    plugin_name = "mjwarp"


def test_designs_group_by_structure_and_differ_per_world() -> None:
    hop, ant = HopperSpace(), AntSpace()
    rng = np.random.default_rng(0)
    hops = [hop.to_robot(d) for d in hop.sample(2, rng)]
    ants = [ant.to_robot(d) for d in ant.sample(2, rng)]
    robots = [hops[0], ants[0], hops[1], ants[1]]
    task = LocomotionTask(max_steps=50)
    mixed = DeviceLocomotion(MjwarpShard("cpu"), robots, task, seed=[1, 2, 3, 4])
    groups = mixed.shard.groups
    assert sorted(g.rows for g in groups) == [[0, 2], [1, 3]]
    for g in groups:  # derived by comparing the compiled models: what a design changes, and only that
        assert {"body_pos", "body_mass", "body_inertia", "geom_size"} <= set(g.fields)
        models = [c.model for c in g.compiled]
        assert g.fields == per_world_fields(models)
        for name in g.fields:
            np.testing.assert_allclose(getattr(g.model, name).numpy().reshape(len(models), -1),
                                       np.stack([getattr(m, name) for m in models]).reshape(len(models), -1),
                                       rtol=1e-6, atol=1e-6)
    assert per_world_fields([g.compiled[0].model]) == []
    # each group steps as it would alone
    alone = DeviceLocomotion(MjwarpShard("cpu"), [hops[0], hops[1]], task, seed=[1, 3])
    obs, obs_alone = mixed.reset(), alone.reset()
    np.testing.assert_array_equal(obs[[0, 2], : obs_alone.shape[1]], obs_alone)
    actions = np.random.default_rng(1).uniform(-1, 1, (5, 4, mixed.jmask.shape[1]))
    for a in actions:
        obs, reward, *_ = mixed.step(a)
        obs_alone, reward_alone, *_ = alone.step(a[[0, 2]])
    np.testing.assert_allclose(obs[[0, 2], : obs_alone.shape[1]], obs_alone, atol=1e-6)
    np.testing.assert_allclose(reward[[0, 2]], reward_alone, atol=1e-6)
    # a design of a new structure starts a new group
    mixed.set_robots([hops[0], ants[0], hops[1]])
    assert sorted(g.rows for g in mixed.shard.groups) == [[0, 2], [1]]


def test_registered_and_bad_device_is_a_config_error() -> None:
    from coopt_core.registry import Registry

    reg = Registry()
    sim = reg.create("sim", "mjwarp")
    assert sim.accepts == ("articulated",) and sim.device == "cpu"
    with pytest.raises(ConfigError, match="Did you mean 'cuda'"):
        reg.create("sim", "mjwarp", {"device": "cudaa"})


def test_coopt_run_hopper_and_hexapod_grammar_smoke(tmp_path: Path) -> None:
    """``coopt run +space=... +sim=mjwarp budget=smoke``, shortened, end to end: training, evaluation,
    exports and the video; both runs at once (two processes), the second loading the first's kernels
    where they share them."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "osmesa")}
    coopt = str(Path(sys.executable).with_name("coopt"))
    short = ["+sim=mjwarp", "budget=smoke", "progress=false", "threads=1", "algorithm.total_steps=128",
             "algorithm.steps_per_iter=128", "algorithm.designs_per_iter=3", "algorithm.eval_episodes=1",
             "trainer.n_steps=32", "task.max_steps=32"]
    procs = {}
    for space in ("hopper", "hexapod_grammar"):
        (tmp_path / space).mkdir()
        procs[space] = subprocess.Popen([coopt, "run", f"+space={space}", *short], cwd=tmp_path / space, env=env,
                                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for space, proc in procs.items():
        out, _ = proc.communicate(timeout=400)
        assert proc.returncode == 0, out[-3000:]
        run_dir = next(p.parent for p in (tmp_path / space).glob("runs/*/*/summary.json"))
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["sim"] == "mjwarp" and summary["space"] == space
        rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
        assert rows and all(np.isfinite(r["return_mean"]) for r in rows)
        assert (run_dir / "designs" / "best" / "robot.xml").exists()
        assert (run_dir / "designs" / "best.mp4").stat().st_size > 0
        if space == "hexapod_grammar":
            assert summary["controller"] == "morphology_transformer"


def test_a_scene_mujoco_warp_cannot_simulate_is_a_config_error() -> None:
    import mujoco
    from coopt_mjwarp.device import warp_device
    from coopt_mjwarp.worlds import WorldGroup
    from coopt_mujoco.compile import compile_robot

    c = compile_robot(HopperSpace().to_robot(HopperSpace().default()))
    c.model.opt.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE  # noslip with it: not in MuJoCo Warp
    c.model.opt.noslip_iterations = 1
    with pytest.raises(ConfigError, match=r"MuJoCo Warp cannot simulate robot 'hopper'.*noslip.*\+sim=mujoco"):
        WorldGroup([c], [0], warp_device("cpu"), 4)
