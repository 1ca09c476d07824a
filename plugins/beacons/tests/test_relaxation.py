from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from coopt_beacons.relaxation import SoftmaxRelaxation
from coopt_beacons.space import BeaconGridSpace

from coopt_core.errors import ConfigError
from coopt_core.testing import DesignDistributionContract


def _space() -> BeaconGridSpace:
    space = BeaconGridSpace("office", channels=3, grid=[4, 3])
    space.name = "beacon_grid"
    return space


class TestSoftmaxRelaxationContract(DesignDistributionContract):
    def make_distribution(self) -> SoftmaxRelaxation:
        dist = SoftmaxRelaxation(_space(), init_std=0.5)
        dist.reset_parameters(torch.Generator().manual_seed(0))
        return dist


def test_schedules_follow_the_paper() -> None:
    dist = SoftmaxRelaxation(_space())
    assert dist.alpha(0) == 1.0
    assert dist.alpha(400_000) == pytest.approx(1.0 + 1.25e-9 * 400_000**2)  # 201
    assert math.isinf(dist.alpha(900_000))
    assert [dist.lam(t) for t in (0, 99_999, 100_000, 250_000)] == pytest.approx([0.2, 0.2, 0.05, 0.0125])
    fixed = SoftmaxRelaxation(_space(), lam=0.1, lam_schedule="fixed")
    assert fixed.lam(500_000) == 0.1
    with pytest.raises(ConfigError, match="Did you mean 'annealed'"):
        SoftmaxRelaxation(_space(), lam_schedule="anealed")


def test_probs_regulariser_and_hard_switch() -> None:
    dist = SoftmaxRelaxation(_space(), lam=0.3, lam_schedule="fixed")
    assert dist.entropy() == pytest.approx(12 * math.log(4))  # w = 0: uniform over none + 3 channels
    assert float(dist.expected_beacons().detach()) == pytest.approx(12 * 0.75)
    reg = dist.regularizer()
    reg.backward()
    # the penalty pushes weight from the channels to "none"
    assert torch.all(dist.w.grad[:, 0] < 0) and torch.all(dist.w.grad[:, 1:] > 0)
    assert float(reg.detach()) == pytest.approx(0.3 * 0.75)
    with torch.no_grad():
        dist.w.copy_(torch.randn(12, 4, generator=torch.Generator().manual_seed(3)))
    dist.set_time(900_000)
    assert dist.hard
    p = dist.probs()
    assert torch.equal(p.argmax(1), dist.w.argmax(1)) and torch.equal(p.sum(1), torch.ones(12))
    np.testing.assert_array_equal(dist.mode(), dist.w.argmax(1).numpy())
