"""The morphology-aware transformer actor-critic: mixed batches, masking, layout, save/load."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from coopt_grammar.space import HexapodGrammarSpace
from coopt_grammar.transformer_policy import MorphologyTransformerPolicy, build_layout

pytest.importorskip("coopt_robot")


@pytest.fixture(scope="module")
def setup():
    space = HexapodGrammarSpace()
    designs = space.sample(12, np.random.default_rng(0))
    lays = [build_layout(space, d) for d in designs]
    obs_dim = max(lay.obs_size for lay in lays) + 5
    torch.manual_seed(0)
    pol = MorphologyTransformerPolicy("hexapod", obs_dim=obs_dim, act_dim=space.max_actuators(),
                                      feat_dim=space.feature_dim, d_model=32, embed=16, hidden=32)
    return space, designs, lays, pol, obs_dim


def test_layout_follows_locomotion_observation(setup):
    space, designs, lays, _, _ = setup
    for d, lay in zip(designs, lays):
        robot = space.robot(d)
        acts = sorted(int(a) for a in lay.act_index[lay.act_index >= 0])
        assert acts == list(range(robot.num_actuators))
        assert lay.tokens == len(space.graph(d).nodes)
        assert sorted(lay.foot_obs[lay.foot_obs >= 0]) == [8 + 2 * robot.num_actuators + k
                                                          for k in range(len(robot.feet))]
        assert lay.dof_mask.sum() == robot.num_actuators


def test_padding_does_not_change_real_outputs(setup):
    space, designs, lays, pol, obs_dim = setup
    rng = np.random.default_rng(1)
    obs = torch.tensor(rng.normal(size=(len(designs), obs_dim)), dtype=torch.float32)
    for i, lay in enumerate(lays):  # garbage in every padded entry
        obs[i, lay.obs_size:] = 1e3
    feats = torch.tensor(np.stack([space.features(d) for d in designs]))
    with torch.no_grad():
        mean, value = pol(pol.inputs(obs, feats))
        for i, lay in enumerate(lays):
            alone_mean, alone_value = pol.forward_designs(obs[i: i + 1, : lay.obs_size], [designs[i]])
            torch.testing.assert_close(alone_mean[0, : lay.act_size], mean[i, : lay.act_size], atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(alone_value[0], value[i], atol=1e-5, rtol=1e-5)
            assert torch.all(mean[i, lay.act_size:] == 0)
        perm = torch.randperm(len(designs))
        mean_p, value_p = pol(pol.inputs(obs[perm], feats[perm]))
        torch.testing.assert_close(mean_p, mean[perm], atol=1e-5, rtol=1e-5)
    # and the outputs do depend on the real observations
    obs2 = obs.clone()
    obs2[:, 8] += 1.0
    assert not torch.allclose(pol(pol.inputs(obs2, feats))[1], value)


def test_gradients_and_save_load(setup, tmp_path):
    space, designs, lays, pol, obs_dim = setup
    obs = torch.randn(len(designs), obs_dim)
    feats = torch.tensor(np.stack([space.features(d) for d in designs]))
    act_mask = torch.zeros(len(designs), pol.act_dim)
    for i, lay in enumerate(lays):
        act_mask[i, : lay.act_size] = 1
    mean, value = pol(pol.inputs(obs, feats))
    loss = -pol.log_prob(mean, torch.zeros_like(mean), act_mask).mean() + value.pow(2).mean()
    loss.backward()
    grads = [p.grad for p in pol.parameters() if p.requires_grad]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    pol.save(tmp_path / "policy.pt")
    again = MorphologyTransformerPolicy.load(tmp_path / "policy.pt")
    with torch.no_grad():
        torch.testing.assert_close(again(again.inputs(obs, feats))[0], pol(pol.inputs(obs, feats))[0])
