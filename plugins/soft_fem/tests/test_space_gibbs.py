"""The design space (count, symmetry, encoding) and the Gibbs distribution."""

import json
import math

import numpy as np
import pytest
import torch
from coopt_soft_fem.gibbs import GibbsDistribution, beta_for_entropy, entropy_of
from coopt_soft_fem.space import BASELINE, SoftCrawlerSpace, all_designs, canonical

from coopt_core.errors import InvalidDesignError
from coopt_core.testing import DesignDistributionContract, DesignSpaceContract


def _space(**kw):
    s = SoftCrawlerSpace(**kw)
    s.name = "soft_crawler"
    return s


class TestSpaceContract(DesignSpaceContract):
    def make_space(self):
        return _space()

    def invalid_designs(self):
        return [None, "x", (1, 1), (1, 1, 0, 0, 0, 0, 0, 0), (1, 1, 1, 1, 1, 1, 1, 0), (4, 1, 1, 0, 0, 0, 0, 0),
                (1.5, 1, 1, 0, 0, 0, 0, 0)]


def test_counts_are_computed():
    raw = all_designs(3, 6)
    assert len(raw) == sum(math.comb(8, k) * 3**k for k in range(3, 7)) == 41202
    # identify regulator relabelings: the orbit of each design under S_3 on labels
    classes = {canonical(d) for d in raw}
    assert len(classes) == 6972
    # canonical form is invariant under every relabeling
    from itertools import permutations

    d = (3, 0, 1, 1, 0, 2, 0, 0)
    for perm in permutations((1, 2, 3)):
        relabel = tuple(0 if r == 0 else perm[r - 1] for r in d)
        assert canonical(relabel) == canonical(d)
    assert _space().size() == 6972 and _space(symmetry=False).size() == 41202


def test_encoding_and_symmetric_validation():
    s = _space()
    f = s.features(BASELINE).reshape(8, 4)
    assert f.sum() == 8 and f[0, 1] == 1 and f[2, 0] == 1 and f[4, 2] == 1
    assert s.validate((2, 2, 0, 0, 1, 1, 0, 0)) == BASELINE  # relabeled baseline is the baseline
    assert s.index((3, 3, 0, 0, 1, 1, 0, 0)) == s.index(BASELINE)
    with pytest.raises(InvalidDesignError, match="7 legs"):
        s.validate((1, 1, 1, 1, 1, 1, 1, 0))


def test_beta_hits_entropy_target(rng):
    r = rng.normal(size=500)
    for target in (np.log(500) * 0.9, 3.0, 1.0, 0.2):
        beta = beta_for_entropy(r, target)
        assert entropy_of(beta, r) == pytest.approx(target, abs=1e-6)
    assert beta_for_entropy(r, np.log(500)) == 0.0


class TestGibbsContract(DesignDistributionContract):
    def make_distribution(self):
        return GibbsDistribution(_space(), decay_start=10, decay_end=20)


def test_gibbs_schedule_concentrates_on_best():
    s = _space()
    dist = GibbsDistribution(s, decay_start=100, decay_end=200)
    gen = torch.Generator().manual_seed(0)
    designs, _ = dist.sample(200, gen)
    assert dist.entropy() == pytest.approx(np.log(6972))
    best = (1, 0, 1, 0, 1, 0, 0, 0)
    returns = [1.0 if d != best else 5.0 for d in designs]
    dist.update(designs + [best], returns + [5.0])
    dist.on_env_steps(50)
    assert dist.entropy() == pytest.approx(np.log(6972))  # still uniform before decay_start
    dist.on_env_steps(150)
    assert dist.entropy() == pytest.approx(0.5 * np.log(6972), abs=1e-6)
    dist.on_env_steps(200)
    assert dist.entropy() < 0.05
    assert dist.mode() == s.validate(best)
    samples, _ = dist.sample(50, gen)
    assert sum(d == s.validate(best) for d in samples) >= 45


def test_weighted_returns_are_the_distribution_over_returns(tmp_path):
    from coopt_core.plots import plot_weighted_returns

    s = _space()
    dist = GibbsDistribution(s, decay_start=0, decay_end=10)
    designs = list(s.enumerate())[:3]
    dist.on_env_steps(5)  # entropy target halfway down
    metrics = dist.update(designs, [1.0, 2.0, 4.0])
    values, weights = metrics["weighted_return_values"], metrics["weighted_return_weights"]
    assert sum(weights) == pytest.approx(1.0)
    p = dist.probs().numpy()
    # the unevaluated designs keep R = 0 (the lowest bin); the three evaluated ones have their own bins
    assert values == pytest.approx([0.0, 1.0, 2.0, 4.0])
    assert weights[1:] == pytest.approx(p[:3].tolist()) and weights[0] == pytest.approx(p[3:].sum())
    assert metrics["design_return_max"] == 4.0
    records = [{"progress": 10 * k, **dist.update(designs[:1], [float(k)])} for k in range(3)]
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    assert plot_weighted_returns(tmp_path).name == "weighted_returns.png"
