"""The autoregressive transformer design distribution."""

from __future__ import annotations

from collections import Counter as Tally

import numpy as np
import torch
import yaml
from coopt_grammar.autoregressive import GrammarTransformerDistribution
from coopt_grammar.space import GrammarDesignSpace, HexapodGrammarSpace
from coopt_grammar.testing import CHAIN, TINY
from scipy.stats import chisquare

from coopt_core.testing import DesignDistributionContract


def _tiny():
    return GrammarDesignSpace(yaml.safe_load(TINY))


class TestOnTinyGrammar(DesignDistributionContract):
    def make_distribution(self):
        return GrammarTransformerDistribution(_tiny(), d_model=16, seed=0)


class TestOnHexapodGrammar(DesignDistributionContract):
    def make_distribution(self):
        return GrammarTransformerDistribution(HexapodGrammarSpace(), d_model=16, seed=0)


def test_log_probs_sum_to_one_over_all_designs():
    for space in (_tiny(), GrammarDesignSpace(yaml.safe_load(CHAIN), max_nodes=7)):  # the chain is recursive
        dist = GrammarTransformerDistribution(space, d_model=16, seed=1)
        designs = list(space.enumerate())
        total = float(dist.log_prob(designs).detach().exp().sum())
        assert abs(total - 1.0) < 1e-5, (space.grammar.name, total)
        # and it is not simply uniform: the network has an opinion
        assert float(dist.log_prob(designs).detach().std()) > 1e-3


def test_samples_follow_the_probabilities():
    space = _tiny()
    dist = GrammarTransformerDistribution(space, d_model=16, seed=2)
    designs = list(space.enumerate())
    probs = dist.log_prob(designs).exp().detach().double().numpy()
    n = 4000
    drawn, _ = dist.sample(n, torch.Generator().manual_seed(0))
    tally = Tally(space.index(d) for d in drawn)
    observed = np.array([tally.get(i, 0) for i in range(len(designs))])
    assert chisquare(observed, probs / probs.sum() * n).pvalue > 1e-3


def test_update_moves_mass_to_rewarded_designs():
    space = _tiny()
    dist = GrammarTransformerDistribution(space, d_model=16, seed=3, lr=0.01, max_grad_norm=1.0)
    designs = list(space.enumerate())
    good = torch.tensor(["two" in d.preorder() and "J:BALL" == d.preorder()[-1] for d in designs])
    before = float(dist.log_prob(designs).detach().exp()[good].sum())
    gen = torch.Generator().manual_seed(0)
    for _ in range(15):
        batch, _ = dist.sample(32, gen)
        dist.update(batch, [float("two" in d.preorder() and d.preorder()[-1] == "J:BALL") for d in batch])
    after = float(dist.log_prob(designs).detach().exp()[good].sum())
    assert after > before + 0.3, (before, after)
