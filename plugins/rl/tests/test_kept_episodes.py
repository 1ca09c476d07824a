"""ppo's kept episodes in checkpoints: exact resumes on MuJoCo batches, clear errors for damaged ones."""

from __future__ import annotations

import copy
import os
from pathlib import Path

import numpy as np
import pytest
import test_training_contract as contracts
import torch
from omegaconf import OmegaConf
from rl_toys import SMALL_MLP, SMALL_PPO

from coopt_core.checkpoint import CorruptCheckpointError, load_tensors, save_tensors
from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.testing import ControllerTrainerContract


class MujocoPPOContract(ControllerTrainerContract):
    """The trainer contract on the MuJoCo Hopper in two worker processes (only its resume check runs here)."""

    train_steps = 2 * 20 + 2 * 7  # one 20-step episode per design, and 7 steps of the next
    timing_metrics = contracts.TestPPOTrainer.timing_metrics
    simulator: tuple[str, dict] = ("mujoco", {"workers": 2, "executor": "process"})

    def make_context(self, run_dir: Path, seed: int) -> RunContext:
        os.environ.setdefault("MUJOCO_GL", "osmesa")
        import coopt_mujoco.plugin
        import coopt_rl.plugin
        import coopt_roboschool.plugin

        plugins = [coopt_rl.plugin, coopt_mujoco.plugin, coopt_roboschool.plugin]
        if self.simulator[0] == "mjwarp":
            import coopt_mjwarp.plugin

            plugins.append(coopt_mjwarp.plugin)
        registry = Registry(plugins=plugins, load_entry_points=False)
        cfg = OmegaConf.create({"trainer": SMALL_PPO, "controller": SMALL_MLP})
        return RunContext(
            cfg=cfg, space=registry.create("space", "hopper", {}),
            simulator=registry.create("sim", *self.simulator),
            task=registry.create("task", "locomotion", {"max_steps": 20}), seed=seed,
            np_rng=np.random.default_rng(seed), torch_gen=torch.Generator().manual_seed(seed), run_dir=run_dir,
            registry=registry,
        )


def test_ppo_on_mujoco_resumes_its_kept_episodes_exactly(tmp_path: Path) -> None:
    pytest.importorskip("coopt_mujoco")
    pytest.importorskip("coopt_roboschool")
    assert MujocoPPOContract()._resumes(tmp_path, same_designs=True, check=True)


class MjwarpPPOContract(MujocoPPOContract):
    """The same on MuJoCo Warp's device batch (Warp's CPU device): tensors from the batch to PPO and back."""

    simulator = ("mjwarp", {"device": "cpu", "tensors": True})


def test_ppo_on_mjwarp_resumes_its_kept_episodes_exactly(tmp_path: Path) -> None:
    pytest.importorskip("coopt_mjwarp")
    pytest.importorskip("coopt_roboschool")
    assert MjwarpPPOContract()._resumes(tmp_path, same_designs=True, check=True)


def checkpointed(tmp_path: Path):
    """A toy ppo trainer after one call (its batch mid-episode), its checkpoint, and a fresh trainer."""
    contract = contracts.TestPPOTrainer()
    ctx, trainer = contract._fresh(tmp_path, seed=0)
    trainer.train(contract.train_designs(ctx, 0), contract.train_steps)
    state = trainer.state_dict()
    assert set(state["episodes"]) == {"designs", "seed", "age", "batch", "learner"}
    save_tensors(tmp_path / "state.pt", state)
    return load_tensors(tmp_path / "state.pt"), contract._fresh(tmp_path, seed=0)[1]


def damaged_designs(state):
    state["episodes"]["batch"]["designs"].pop()


def damaged_env(state):
    state["episodes"]["batch"]["designs"][0]["engine"]["env"] = "x"


def damaged_worker(state):
    state["episodes"]["batch"]["designs"][1]["worker"] = "RigidWorker"


def damaged_observations(state):
    state["episodes"]["learner"]["obs"] = state["episodes"]["learner"]["obs"][:1]


@pytest.mark.parametrize(("damage", "detail"), [
    (damaged_designs, "holds 1 designs' episodes; this batch has 2 designs"),
    (damaged_env, "holds a str as 'env'; it must be dict"),
    (damaged_worker, "was taken from a RigidWorker: another simulator's batch"),
    (damaged_observations, "episodes of observations"),
])
def test_damaged_kept_episodes_are_one_clear_error(tmp_path: Path, damage, detail: str) -> None:
    state, fresh = checkpointed(tmp_path)
    fresh.load_state_dict(copy.deepcopy(state))  # the undamaged state loads
    damage(state)
    with pytest.raises(CorruptCheckpointError) as info:
        fresh.load_state_dict(state)
    message = str(info.value)
    assert message.startswith("The checkpoint's unfinished episodes of trainer 'ppo' (trainer.keep_episodes=true) "
                              "do not restore into a batch of their designs on simulator 'toy'")
    assert detail in message and "\n" not in message


def test_controller_state_holds_no_episodes(tmp_path: Path) -> None:
    state, fresh = checkpointed(tmp_path)
    fresh.load_state_dict(state)
    assert "episodes" not in fresh.controller_state() and "episodes" in fresh.state_dict()
