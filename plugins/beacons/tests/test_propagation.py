from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from coopt_beacons.propagation import LocalizationTask, RFPropagation, RFSignalModel
from coopt_beacons.space import BeaconGridSpace

from coopt_core.errors import ConfigError
from coopt_core.testing import DifferentiableSimulatorContract


def _task() -> LocalizationTask:
    task = LocalizationTask()
    task.name = "localization"
    return task


def _model(
    path: Path, channels: int = 2, grid: list | None = None, **params: float
) -> tuple[BeaconGridSpace, RFSignalModel]:
    space = BeaconGridSpace(str(path), channels=channels, grid=grid)
    space.name = "beacon_grid"
    sim = RFPropagation(**params)
    sim.name = "rf_propagation"
    return space, sim.make_model(space, _task())


class TestRFPropagationContract(DifferentiableSimulatorContract):
    def make_simulator(self) -> RFPropagation:
        sim = RFPropagation()
        sim.name = "rf_propagation"
        return sim

    def make_space(self) -> BeaconGridSpace:
        space = BeaconGridSpace("atrium", channels=4, grid=[5, 5])
        space.name = "beacon_grid"
        return space

    def make_task(self) -> LocalizationTask:
        return _task()

    def forward(self, model: torch.nn.Module, space: BeaconGridSpace) -> tuple[torch.Tensor, list[torch.Tensor]]:
        w = torch.zeros(25, 5, requires_grad=True)
        gen = torch.Generator().manual_seed(0)
        s = model(torch.softmax(w, 1), model.sample_locations(64, gen), gen)
        return s.sum(), [w]


def test_single_beacon_power_follows_eq_2_4(room_map: Path) -> None:
    """One beacon per channel: the phase drops out and s_c = P0 r^-zeta beta^o exactly (no noise)."""
    space, model = _model(room_map, channels=2, grid=[5, 3], noise_var=0.0)
    xy = space.locations
    outside = 0  # (1/6, 0.175)
    inside = int(np.argmin(((xy - [0.5, 0.35]) ** 2).sum(1)))  # the room spans [0.4, 0.6] x [0.25, 0.45]
    assert np.allclose(xy[inside], [0.5, 0.35])
    alloc = np.zeros(15, dtype=int)
    alloc[outside], alloc[inside] = 1, 2
    recv = torch.tensor([[0.9, 0.1], [0.5, 0.4]])  # outside the room, inside it
    crossings = {outside: [0, 1], inside: [1, 0]}
    s = model.signals_hard(alloc, recv, torch.Generator().manual_seed(0))[0]
    for ch, loc in ((0, outside), (1, inside)):
        for r_idx in range(2):
            r = float(np.linalg.norm(xy[loc] - recv[r_idx].numpy()))
            expected = 6.25e-4 * r**-2.0 * math.exp(-1.0) ** crossings[loc][r_idx]
            assert float(s[r_idx, ch]) == pytest.approx(expected, rel=1e-4)
    # saturation: a receiver on top of a beacon (distance clamped at 0.001) reads tau = 1
    s_near = model.signals_hard(alloc, torch.tensor(xy[inside:inside + 1], dtype=torch.float32))[0]
    assert float(s_near[0, 1]) == 1.0


def test_gradient_wrt_allocation_weights_matches_finite_differences(room_map: Path) -> None:
    """Relaxed model, phases and noise fixed by reseeding the generator: autograd vs central differences."""
    space, model = _model(room_map, channels=2, tau=1e3, prune_below=0.0)
    model = model.double()
    locs = torch.tensor([[0.2, 0.1], [0.55, 0.3], [0.8, 0.65], [0.45, 0.4]], dtype=torch.float64)
    alpha = 3.0

    def f(w: torch.Tensor) -> torch.Tensor:
        return model(torch.softmax(alpha * w, 1), locs, torch.Generator().manual_seed(123))

    w = (torch.randn(12, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64) * 0.3).requires_grad_()
    assert torch.autograd.gradcheck(f, (w,), eps=1e-6, atol=1e-7, rtol=1e-4)
    # and a scalar loss with the regulariser through backward, checked entry by entry
    proj = torch.randn(4, 2, generator=torch.Generator().manual_seed(2), dtype=torch.float64)

    def loss(w: torch.Tensor) -> torch.Tensor:
        p = torch.softmax(alpha * w, 1)
        return (model(p, locs, torch.Generator().manual_seed(7)) * proj).sum() + 0.2 * (1 - p[:, 0]).sum() / 12

    loss(w).backward()
    eps = 1e-6
    for i, j in [(0, 0), (3, 1), (5, 2), (11, 1)]:
        wp, wm = w.detach().clone(), w.detach().clone()
        wp[i, j] += eps
        wm[i, j] -= eps
        fd = (loss(wp) - loss(wm)) / (2 * eps)
        assert float(w.grad[i, j]) == pytest.approx(float(fd), rel=1e-5, abs=1e-9)


def test_alpha_to_infinity_recovers_the_hard_model(room_map: Path) -> None:
    space, model = _model(room_map, channels=3, prune_below=0.0)
    model = model.double()
    gen = torch.Generator().manual_seed(0)
    w = torch.randn(12, 4, generator=gen, dtype=torch.float64)
    hard = w.argmax(1)
    w[torch.arange(12), hard] += 0.1  # a margin between the best and second-best entries
    onehot = torch.nn.functional.one_hot(hard, 4).double()
    locs = model.sample_locations(50, gen).double()
    amps = model.amplitudes(locs)
    target = model.measure(amps, onehot[:, 1:], torch.Generator().manual_seed(5))
    gaps = []
    for alpha in (1.0, 10.0, 100.0, 1000.0):
        relaxed = model.measure(amps, torch.softmax(alpha * w, 1)[:, 1:], torch.Generator().manual_seed(5))
        gaps.append(float((relaxed - target).abs().max()))
    assert gaps[0] > 1e-3 and all(a > b for a, b in zip(gaps, gaps[1:])) and gaps[-1] < 1e-12
    # with pruning, a large alpha gives exactly the hard model's measurements (same random draws)
    model.prune_below = 1e-7
    relaxed = model(torch.softmax(1e4 * w, 1), locs, torch.Generator().manual_seed(9))
    exact = model.signals_hard(hard.numpy(), locs, torch.Generator().manual_seed(9))[0]
    torch.testing.assert_close(relaxed, exact)


def test_noise_and_attenuation_parameters(room_map: Path) -> None:
    _, quiet = _model(room_map, noise_var=0.0)
    _, noisy = _model(room_map, noise_var=2.5e-4)
    alloc = np.zeros(12, dtype=int)  # no beacons: only noise is measured
    recv = quiet.sample_locations(4000, torch.Generator().manual_seed(0))
    assert float(quiet.signals_hard(alloc, recv)[0].abs().max()) == 0.0
    # |e|^2 with e ~ N(0, sigma^2 I_2) has mean 2 sigma^2
    assert float(noisy.signals_hard(alloc, recv)[0].mean()) == pytest.approx(5e-4, rel=0.05)
    _, low = _model(room_map, wall_attenuation=0.2)
    assert low.beta == pytest.approx(math.exp(-0.2))
    with pytest.raises(ConfigError, match="sim.beta"):
        RFPropagation(beta=1.5)
    with pytest.raises(ConfigError, match="sim.noise_var"):
        RFPropagation(noise_var=-1.0)


def test_task_checks_protocol() -> None:
    with pytest.raises(ConfigError, match="multiple"):
        LocalizationTask(samples_per_location=30)
    with pytest.raises(ConfigError, match="test_spacing"):
        LocalizationTask(test_spacing=0)
