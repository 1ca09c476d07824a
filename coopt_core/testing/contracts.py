"""The contracts behind :mod:`coopt_core.testing` (pytest test classes to subclass)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from coopt_core.checkpoint import load_tensors, save_tensors
from coopt_core.design_space import DesignSpace
from coopt_core.distribution import DesignDistribution
from coopt_core.errors import CooptError, InvalidDesignError
from coopt_core.simulator import DifferentiableSimulator, EpisodicSimulator
from coopt_core.task import Task


class DesignSpaceContract:
    """Checks a :class:`DesignSpace`: sampling, validation, features, JSON round trip, enumeration."""

    def make_space(self) -> DesignSpace:
        """Return the space under test."""
        raise NotImplementedError

    def invalid_designs(self) -> list[Any]:
        """Designs the space must reject (override to add space-specific ones)."""
        return [None, "not a design"]

    @pytest.fixture
    def space(self) -> DesignSpace:
        return self.make_space()

    def test_kind_is_declared(self, space: DesignSpace) -> None:
        assert isinstance(space.kind, str) and space.kind, "set the class attribute `kind`"

    def test_samples_are_valid_and_seeded(self, space: DesignSpace) -> None:
        a = space.sample(5, np.random.default_rng(0))
        b = space.sample(5, np.random.default_rng(0))
        assert len(a) == 5
        for x, y in zip(a, b):
            assert json.dumps(space.to_json(x), sort_keys=True) == json.dumps(space.to_json(y), sort_keys=True)

    def test_default_is_valid(self, space: DesignSpace) -> None:
        space.validate(space.default())

    def test_features_shape_and_finite(self, space: DesignSpace) -> None:
        for design in [space.default(), *space.sample(3, np.random.default_rng(1))]:
            f = space.features(design)
            assert f.dtype == np.float32 and f.shape == (space.feature_dim,)
            assert np.all(np.isfinite(f))

    def test_json_round_trip(self, space: DesignSpace) -> None:
        for design in space.sample(4, np.random.default_rng(2)):
            data = json.loads(json.dumps(space.to_json(design)))
            again = space.from_json(data)
            assert json.dumps(space.to_json(again), sort_keys=True) == json.dumps(data, sort_keys=True)

    def test_invalid_designs_rejected(self, space: DesignSpace) -> None:
        for bad in self.invalid_designs():
            with pytest.raises(InvalidDesignError):
                space.validate(bad)

    def test_enumeration_matches_size(self, space: DesignSpace) -> None:
        size = space.size()
        if size is None:
            with pytest.raises(TypeError):
                space.enumerate()
        elif size <= 100_000:
            assert sum(1 for _ in space.enumerate()) == size


class EpisodicSimulatorContract:
    """Checks an :class:`EpisodicSimulator` on a space: env checker, batches, seeding and, where its
    batches snapshot (optional), that a restored batch steps on bit for bit."""

    def make_simulator(self) -> EpisodicSimulator:
        raise NotImplementedError

    def make_space(self) -> DesignSpace:
        raise NotImplementedError

    def make_task(self) -> Task:
        return Task()

    steps = 20
    snapshot_steps = 3
    """Steps a restored batch is compared over (after one step before the snapshot)."""

    @pytest.fixture
    def parts(self) -> tuple[EpisodicSimulator, DesignSpace, Task]:
        sim, space, task = self.make_simulator(), self.make_space(), self.make_task()
        for obj, name in ((sim, "sim"), (space, "space"), (task, "task")):
            if not obj.name:
                obj.name = f"test_{name}"
        return sim, space, task

    def test_env_passes_gymnasium_checker(self, parts: Any) -> None:
        from gymnasium.utils.env_checker import check_env

        sim, space, task = parts
        env = sim.make_env(space, space.default(), task, seed=0)
        check_env(env.unwrapped, skip_render_check=True)
        env.close()

    def test_same_seed_same_trajectory(self, parts: Any) -> None:
        sim, space, task = parts
        out = []
        for _ in range(2):
            env = sim.make_env(space, space.default(), task, seed=0)
            obs, _ = env.reset(seed=3)
            traj = [np.asarray(obs).copy()]
            for _ in range(self.steps):
                obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
                traj.append(np.asarray(obs).copy())
            out.append(np.stack(traj))
            env.close()
        np.testing.assert_allclose(out[0], out[1])

    def test_batch_of_different_designs(self, parts: Any) -> None:
        sim, space, task = parts
        designs = space.sample(3, np.random.default_rng(0))
        batch = sim.make_batch(space, designs, task, seed=0)
        obs = batch.reset(seed=0)
        assert obs.shape == (3, batch.obs_dim) and batch.act_mask.shape[0] == 3
        assert batch.features.shape == (3, space.feature_dim)
        rng = np.random.default_rng(0)
        for _ in range(self.steps):
            res = batch.step(rng.uniform(-1, 1, size=(3, batch.act_dim)))
            assert res.obs.shape == obs.shape and np.all(np.isfinite(res.obs))
            assert np.all(np.isfinite(res.reward))
        batch.close()

    def test_restored_batch_steps_on_bit_for_bit(self, parts: Any, tmp_path: Path) -> None:
        """Where the batches snapshot (:meth:`~coopt_core.batch.DesignBatchEnv.snapshot` is not None),
        a fresh batch restored from a checkpoint's copy of it steps as the snapshotted one did."""
        sim, space, task = parts
        designs = space.sample(2, np.random.default_rng(0))
        rng = np.random.default_rng(0)
        batch = sim.make_batch(space, designs, task, seed=0)
        try:
            batch.reset(seed=0)
            batch.step(rng.uniform(-1, 1, size=(2, batch.act_dim)))
            snapshot = batch.snapshot()
            if snapshot is None:
                return  # the simulator's batches take no snapshots: nothing to check
            save_tensors(tmp_path / "snapshot.pt", snapshot)
            actions = rng.uniform(-1, 1, size=(self.snapshot_steps, 2, batch.act_dim))
            expected = [batch.step(a) for a in actions]
        finally:
            batch.close()
        restored = sim.make_batch(space, designs, task, seed=0)
        try:
            restored.restore(load_tensors(tmp_path / "snapshot.pt"))
            for t, (a, want) in enumerate(zip(actions, expected)):
                got = restored.step(a)
                for name in ("obs", "reward", "terminated", "truncated", "final_obs"):
                    np.testing.assert_array_equal(getattr(got, name), getattr(want, name),
                                                  err_msg=f"{name} at step {t} after the restore")
                assert got.episodes == want.episodes, f"episodes at step {t} after the restore"
        finally:
            restored.close()

    def test_rejects_incompatible_space(self, parts: Any) -> None:
        from coopt_core.design_space import BoxDesignSpace

        sim, _, task = parts

        class Other(BoxDesignSpace):
            kind = "__no_simulator_accepts_this__"

        other = Other(["x"], [0.0], [1.0])
        other.name = "other"
        with pytest.raises(CooptError):
            sim.make_env(other, other.default(), task)


class DifferentiableSimulatorContract:
    """Checks a :class:`DifferentiableSimulator`: a model whose output has finite gradients."""

    def make_simulator(self) -> DifferentiableSimulator:
        raise NotImplementedError

    def make_space(self) -> DesignSpace:
        raise NotImplementedError

    def make_task(self) -> Task:
        return Task()

    def forward(self, model: torch.nn.Module, space: DesignSpace) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """Run the model on a relaxed design; return a scalar and the leaf tensors it depends on."""
        raise NotImplementedError

    def test_model_is_differentiable(self) -> None:
        sim, space, task = self.make_simulator(), self.make_space(), self.make_task()
        model = sim.make_model(space, task)
        out, leaves = self.forward(model, space)
        assert out.dim() == 0 and torch.isfinite(out)
        out.backward()
        for leaf in leaves:
            assert leaf.grad is not None and torch.all(torch.isfinite(leaf.grad))
            assert float(leaf.grad.abs().sum()) > 0, "the output does not depend on the design"


class DesignDistributionContract:
    """Checks a :class:`DesignDistribution`: valid samples, log-probs, seeding, updates, state round trip."""

    def make_distribution(self) -> DesignDistribution:
        raise NotImplementedError

    @pytest.fixture
    def dist(self) -> DesignDistribution:
        return self.make_distribution()

    def test_samples_are_valid_designs(self, dist: DesignDistribution) -> None:
        designs, logp = dist.sample(6, torch.Generator().manual_seed(0))
        assert len(designs) == 6 and logp.shape == (6,)
        assert torch.all(torch.isfinite(logp))
        for d in designs:
            dist.space.validate(d)

    def test_log_prob_matches_sample(self, dist: DesignDistribution) -> None:
        designs, logp = dist.sample(4, torch.Generator().manual_seed(1))
        torch.testing.assert_close(dist.log_prob(designs).detach(), logp, rtol=1e-4, atol=1e-4)

    def test_seeded(self, dist: DesignDistribution) -> None:
        a, _ = dist.sample(3, torch.Generator().manual_seed(5))
        b, _ = dist.sample(3, torch.Generator().manual_seed(5))
        sp = dist.space
        assert [sp.to_json(x) for x in a] == [sp.to_json(x) for x in b]

    def test_mode_and_entropy(self, dist: DesignDistribution) -> None:
        dist.space.validate(dist.mode())
        h = dist.entropy()
        assert isinstance(h, float) and (math.isfinite(h) or math.isnan(h))

    def test_update_and_state_round_trip(self, dist: DesignDistribution) -> None:
        designs, _ = dist.sample(8, torch.Generator().manual_seed(2))
        dist.update(designs, list(range(8)))
        state = dist.full_state()
        clone = self.make_distribution()
        clone.load_full_state(state)
        torch.testing.assert_close(clone.log_prob(designs), dist.log_prob(designs))


class PluginContract:
    """Checks an installed plugin: it loads, registers components, and each has a composable config.

    Set ``plugin_name`` to the entry-point name of your plugin.
    """

    plugin_name: str = ""

    def test_plugin_loads_and_configs_compose(self) -> None:
        from coopt_core.hookspecs import all_component_hooks, component_hooks
        from coopt_core.registry import Registry

        reg = Registry()
        broken = [b for b in reg.broken if b.name == self.plugin_name]
        assert not broken, broken[0].reason
        mine = [(t, n) for t in all_component_hooks() for n, c in reg.components[t].items()
                if c.plugin == self.plugin_name]
        assert mine, f"plugin '{self.plugin_name}' registers no component"
        from coopt_core.config import compose_component

        for ctype, name in mine:
            if ctype not in component_hooks():
                continue  # a run-level component (a logger) has no config file
            node = compose_component(reg, ctype, name)
            assert node.name == name, f"config {ctype}/{name}.yaml must have 'name: {name}'"
