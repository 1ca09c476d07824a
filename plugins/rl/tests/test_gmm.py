"""GMM design distribution: densities, gradients, sampling, pruning."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from coopt_rl.gmm import GMMDistribution
from scipy.stats import multivariate_normal

from coopt_core.design_space import BoxDesignSpace, FiniteDesignSpace
from coopt_core.errors import ConfigError, IncompatibleComponentsError


def make(dim: int = 3, **kw) -> tuple[BoxDesignSpace, GMMDistribution]:
    low = np.linspace(0.5, 1.0, dim)
    space = BoxDesignSpace([f"p{i}" for i in range(dim)], low, 3 * low)
    space.name = "box"
    kw = {"components": 4, "seed": 3, **kw}
    gmm = GMMDistribution(space, **kw)
    if "init_std" not in kw:
        k = kw["components"]
        with torch.no_grad():  # distinct, non-trivial variances
            gmm.log_std.copy_(torch.log(torch.linspace(0.2, 0.9, k * dim, dtype=torch.float64)).reshape(k, dim))
    return space, gmm


def reference_logpdf(gmm: GMMDistribution, x: np.ndarray) -> np.ndarray:
    """Mixture density in design coordinates, written directly with scipy."""
    low, high = gmm.low.numpy(), gmm.high.numpy()
    half = (high - low) / 2
    alive = np.flatnonzero(gmm.alive.numpy())
    dens = np.zeros(len(x))
    for k in alive:
        mean = low + (gmm.means[k].detach().numpy() + 1) * half
        std = gmm.log_std[k].detach().exp().numpy() * half
        dens += multivariate_normal(mean, np.diag(std**2)).pdf(x) / len(alive)
    return np.log(dens)


def test_log_prob_matches_scipy_in_design_coordinates():
    space, gmm = make()
    x = np.stack(space.sample(16, np.random.default_rng(0)))
    ours = gmm.log_prob(list(x)).detach().numpy()
    np.testing.assert_allclose(ours, reference_logpdf(gmm, x), rtol=1e-7, atol=1e-7)
    gmm.prune(scores=[1.0, 2.0, 3.0, 4.0], count=2)
    np.testing.assert_allclose(gmm.log_prob(list(x)).detach().numpy(), reference_logpdf(gmm, x), rtol=1e-7)


def test_log_prob_gradients_match_finite_differences():
    space, gmm = make()
    designs = space.sample(5, np.random.default_rng(1))
    weights = torch.tensor([0.3, -1.0, 2.0, 0.5, -0.7], dtype=torch.float64)
    objective = lambda: float((weights * gmm.log_prob(designs)).sum())  # noqa: E731
    gmm.zero_grad()
    (weights * gmm.log_prob(designs)).sum().backward()
    eps = 1e-6
    for param in (gmm.means, gmm.log_std):
        grad = param.grad.clone()
        for idx in np.ndindex(*param.shape):
            with torch.no_grad():
                param[idx] += eps
                up = objective()
                param[idx] -= 2 * eps
                down = objective()
                param[idx] += eps
            assert abs((up - down) / (2 * eps) - float(grad[idx])) < 1e-5 * max(1.0, abs(float(grad[idx])))


def test_score_function_update_is_the_natural_gradient_of_eq_3_3_with_baseline():
    space, gmm = make(lr=0.01, baseline_decay=0.5)
    designs = space.sample(6, np.random.default_rng(2))
    gmm.update(designs, [0.0] * 6)  # sets the baseline to 0 (the first batch's mean)
    returns = np.array([1.0, -2.0, 0.5, 3.0, 0.0, -1.0])
    before = {n: p.detach().clone() for n, p in gmm.named_parameters()}
    # eq. 3.3 with baseline b: grad E[R] ~ mean((R - b) grad log p); advantages scaled by mean |R - b|
    adv = torch.as_tensor(returns) - 0.0
    gmm.zero_grad()
    ((adv / adv.abs().mean() * gmm.log_prob(designs)).mean()).backward()
    ascent = {n: p.grad.clone() for n, p in gmm.named_parameters()}
    metrics = gmm.update(designs, returns.tolist())
    assert metrics["dist_baseline"] == pytest.approx(0.5 * returns.mean())
    k = gmm.num_alive
    sigma2 = (2 * before["log_std"]).exp()
    torch.testing.assert_close(gmm.means.detach() - before["means"], 0.01 * k * sigma2 * ascent["means"])
    torch.testing.assert_close(gmm.log_std.detach() - before["log_std"], 0.01 * k * 0.5 * ascent["log_std"])


def test_update_moves_the_distribution_toward_high_returns():
    space, gmm = make(dim=2, lr=0.1)
    target = np.array([0.6, 2.5])
    gen = torch.Generator().manual_seed(0)
    dist0 = np.linalg.norm(gmm.mode() - target)
    for _ in range(150):
        designs, _ = gmm.sample(32, gen)
        gmm.update(designs, [-float(np.sum((d - target) ** 2)) for d in designs])
    assert np.linalg.norm(gmm.mode() - target) < min(0.15, dist0 / 3)


def test_samples_stay_inside_bounds_and_follow_a_narrow_component():
    space, gmm = make(dim=2, components=1, init_std=0.05, min_std=0.01)
    with torch.no_grad():
        gmm.means.copy_(torch.tensor([[0.0, 0.5]], dtype=torch.float64))
    designs, logp = gmm.sample(4000, torch.Generator().manual_seed(0))
    x = np.stack(designs)
    assert np.all(x >= space.low) and np.all(x <= space.high)
    centre = space.low + (np.array([0.0, 0.5]) + 1) * (space.high - space.low) / 2
    np.testing.assert_allclose(x.mean(0), centre, atol=0.01)
    np.testing.assert_allclose(x.std(0), 0.05 * (space.high - space.low) / 2, rtol=0.05)
    np.testing.assert_allclose(logp.numpy(), gmm.log_prob(designs).detach().numpy())
    # wide components get resampled, never clipped en masse onto the bounds
    _, wide = make(dim=2, components=1, init_std=1.0)
    xw = np.stack(wide.sample(4000, torch.Generator().manual_seed(1))[0])
    assert np.mean(np.any((xw == space.low) | (xw == space.high), axis=1)) < 0.01


def test_entropy_estimate_matches_closed_form_for_one_component():
    space, gmm = make(dim=3, components=1, init_std=0.1)
    std = gmm.log_std[0].detach().exp().numpy() * (space.high - space.low) / 2
    exact = 0.5 * 3 * (1 + math.log(2 * math.pi)) + float(np.sum(np.log(std)))
    assert abs(gmm.entropy() - exact) < 0.1


def test_mode_is_the_densest_component():
    space, gmm = make(dim=2)
    with torch.no_grad():
        gmm.means.copy_(torch.tensor([[-0.8, -0.8], [0.5, 0.2], [0.9, -0.9], [-0.9, 0.9]], dtype=torch.float64))
        gmm.log_std.fill_(math.log(0.3))
        gmm.log_std[1] = math.log(0.05)  # much taller peak
    expected = space.low + (np.array([0.5, 0.2]) + 1) * (space.high - space.low) / 2
    np.testing.assert_allclose(gmm.mode(), expected, atol=1e-3)
    # the mode is a local maximum of the density
    lp = lambda d: float(gmm.log_prob([d]).detach())  # noqa: E731
    m = gmm.mode()
    for delta in ([1e-3, 0], [0, 1e-3], [-1e-3, 0], [0, -1e-3]):
        assert lp(m) >= lp(m + np.array(delta))


def test_pruning_keeps_the_best_components():
    space, gmm = make(dim=2, components=4, prune_every=100, prune_count=1)
    with torch.no_grad():  # well separated components at known places
        gmm.means.copy_(torch.tensor([[-0.8, -0.8], [0.8, 0.8], [-0.8, 0.8], [0.8, -0.8]], dtype=torch.float64))
        gmm.log_std.fill_(math.log(0.1))
    score = {0: -5.0, 1: 10.0, 2: 3.0, 3: -1.0}
    gen = torch.Generator().manual_seed(0)
    assert gmm.on_env_steps(50) == {}  # not yet due
    assert gmm.on_env_steps(100) == {}  # due, but nothing credited yet (warm-up)
    removed = []
    for steps in range(200, 600, 100):
        designs, _ = gmm.sample(64, gen)
        z = gmm.to_unit(designs).numpy()
        comp = [int(np.argmin(np.sum((gmm.means.detach().numpy() - zi) ** 2, 1))) for zi in z]
        gmm.update(designs, [score[c] for c in comp])
        out = gmm.on_env_steps(steps)
        if out:
            removed += out["pruned"]
    assert removed == [0, 3, 2]  # worst first; stops at min_components
    assert gmm.alive.tolist() == [False, True, False, False]
    designs, _ = gmm.sample(200, gen)
    assert np.all(gmm.to_unit(designs).numpy() > 0.3)  # only the best component is sampled


def test_state_round_trip_and_errors():
    space, gmm = make(prune_every=10)
    gmm.prune(scores=[0.0, 1.0, 2.0, 3.0])
    gmm.update(space.sample(4, np.random.default_rng(0)), [1.0, 2.0, 3.0, 4.0])
    other = make(prune_every=10)[1]
    other.load_full_state(gmm.full_state())
    x = space.sample(5, np.random.default_rng(1))
    torch.testing.assert_close(other.log_prob(x), gmm.log_prob(x))
    assert other.alive.tolist() == gmm.alive.tolist()

    class Finite(FiniteDesignSpace):
        kind = "continuous"
        feature_dim = 1
        _size = _enumerate = _sample = _default = _validate = _features = _to_json = _from_json = None

    with pytest.raises(IncompatibleComponentsError, match="low"):
        GMMDistribution(Finite())
    with pytest.raises(ConfigError, match="components"):
        GMMDistribution(space, components=0)


def test_design_mean_std_matches_samples():
    space, gmm = make(dim=2, components=3, init_std=0.1)
    mean, std = gmm.design_mean_std()
    x = np.stack(gmm.sample(20000, torch.Generator().manual_seed(0))[0])
    np.testing.assert_allclose(mean, x.mean(0), rtol=0.02)
    np.testing.assert_allclose(std, x.std(0), rtol=0.05)
