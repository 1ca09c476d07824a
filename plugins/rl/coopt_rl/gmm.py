"""A Gaussian-mixture design distribution for continuous design spaces (thesis chapter 3).

The mixture lives in the space's normalized coordinates ``z = 2 (x - low) / (high - low) - 1``
(the box is ``[-1, 1]^D``), so one learning rate suits every space; densities are reported in design
coordinates (the constant Jacobian of the affine map is included). Mixing weights are uniform over
the components still alive; only means and log standard deviations learn, through the score-function
update of :class:`~coopt_core.distribution.DesignDistribution` (eq. 3.3, with its baseline).

Every design an update sees is credited to the components by their posterior responsibilities;
:meth:`GMMDistribution.prune` removes the components with the lowest mean credited return, and
:meth:`GMMDistribution.on_env_steps` calls it every ``prune_every`` environment steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
import torch

from coopt_core.design_space import Design, DesignSpace
from coopt_core.device import generator_device, resolve_device, to_numpy
from coopt_core.distribution import DesignDistribution
from coopt_core.errors import ConfigError, IncompatibleComponentsError, shown


@runtime_checkable
class BoundedContinuousSpace(Protocol):
    """A design space of continuous parameters in a box (e.g. :class:`~coopt_core.design_space.BoxDesignSpace`
    and the Roboschool spaces): what ``gmm`` needs."""

    low: np.ndarray
    """Lower bounds, one per parameter."""
    high: np.ndarray
    """Upper bounds, one per parameter."""


def box_bounds(space: DesignSpace) -> tuple[np.ndarray, np.ndarray]:
    """The ``low``/``high`` arrays of a bounded continuous space.

    Raises:
        IncompatibleComponentsError: If the space has no (or malformed) bounds.
    """
    if not isinstance(space, BoundedContinuousSpace):
        raise IncompatibleComponentsError(
            f"Design distribution 'gmm' needs a design space with 'low'/'high' bounds (a box of "
            f"continuous parameters); space '{space.name or type(space).__name__}' ({space.kind!r} designs) "
            f"has none. Use a distribution made for that space instead."
        )
    low = np.asarray(space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(space.high, dtype=np.float64).reshape(-1)
    if low.shape != high.shape or not np.all(high > low):
        raise IncompatibleComponentsError(
            f"Design space '{space.name}' has malformed bounds for 'gmm': low={low}, high={high}."
        )
    return low, high


class NaturalGradientSGD(torch.optim.Optimizer):
    """SGD preconditioned by the inverse Fisher information of each mixture component.

    For a diagonal Gaussian of weight ``w`` the Fisher information is ``w / sigma^2`` for the mean
    and ``2 w`` for the log standard deviation, so the step is ``sigma^2 / w`` times the gradient for
    means and ``1 / (2 w)`` times it for log-stds. Unlike Adam (whose step is about ``lr`` in
    parameter units whatever ``sigma`` is) the mean moves in units of the component's own width,
    which keeps the update stable as the components narrow (as in natural evolution strategies).

    Args:
        gmm: The mixture whose ``means`` and ``log_std`` to step.
        lr: Step size.
    """

    def __init__(self, gmm: GMMDistribution, lr: float) -> None:
        super().__init__([gmm.means, gmm.log_std], {"lr": lr})
        self.gmm = gmm

    @torch.no_grad()
    def step(self, closure: Any = None) -> None:  # noqa: D102
        gmm = self.gmm
        lr = self.param_groups[0]["lr"]
        inv_w = float(gmm.num_alive)
        if gmm.means.grad is not None:
            gmm.means -= lr * inv_w * (2 * gmm.log_std).exp() * gmm.means.grad
        if gmm.log_std.grad is not None:
            gmm.log_std -= lr * inv_w * 0.5 * gmm.log_std.grad


class GMMDistribution(DesignDistribution):
    """Mixture of diagonal Gaussians over a bounded continuous design space.

    Args:
        space: A design space with ``low`` and ``high`` arrays (e.g. a ``BoxDesignSpace``).
        components: Number of mixture components (8 in the thesis).
        init_std: Initial standard deviation in normalized units (1.0 = half the range of each
            parameter, so every component spans the bounds).
        min_std: Floor on the standard deviation (normalized units), kept after every update.
        lr: Step size of the score-function update (natural gradient, see :class:`NaturalGradientSGD`).
        baseline_decay: Decay of the moving-average return baseline.
        prune_every: Environment steps between prunings (0 disables pruning).
        prune_count: Components removed at each pruning.
        min_components: Pruning never goes below this many components.
        seed: Seed of the random initial means (independent of the run's generators so that the
            distribution is the same however it is built).
        device: Where the mixture's tensors live (``auto``, ``cpu``, ``cuda``, ``cuda:N``); None: the
            run's ``device`` (the CPU outside a run). Samples are drawn on the generator's device and
            moved, so a seed gives the same designs on every device.

    Raises:
        IncompatibleComponentsError: For a space without bounds.
        ConfigError: For out-of-range parameters.
    """

    accepts: ClassVar[tuple[str, ...]] = ("continuous", "articulated")

    def __init__(
        self,
        space: DesignSpace,
        components: int = 8,
        init_std: float = 1.0,
        min_std: float = 0.02,
        lr: float = 0.1,
        baseline_decay: float = 0.9,
        prune_every: int = 0,
        prune_count: int = 1,
        min_components: int = 1,
        seed: int = 0,
        device: str | None = None,
    ) -> None:
        super().__init__(space, lr=lr, baseline_decay=baseline_decay)
        low, high = box_bounds(space)
        dev = resolve_device(device)
        for key, value, ok, rule in [
            ("components", components, components >= 1, ">= 1"),
            ("init_std", init_std, init_std > 0, "> 0"),
            ("min_std", min_std, 0 < min_std <= init_std, "in (0, init_std]"),
            ("prune_every", prune_every, prune_every >= 0, ">= 0"),
            ("prune_count", prune_count, prune_count >= 1, ">= 1"),
            ("min_components", min_components, 1 <= min_components <= components, "in [1, components]"),
            ("lr", lr, lr > 0, "> 0"),
        ]:
            if not ok:
                raise ConfigError(f"distribution.{key}={shown(value)} is out of range for 'gmm': it must be {rule}.")
        self.low = torch.as_tensor(low, device=dev)
        self.high = torch.as_tensor(high, device=dev)
        self.dim = int(low.size)
        self.min_std = float(min_std)
        self.prune_every = int(prune_every)
        self.prune_count = int(prune_count)
        self.min_components = int(min_components)
        gen = torch.Generator().manual_seed(int(seed))
        means = torch.rand(components, self.dim, generator=gen, dtype=torch.float64) * 2 - 1
        self.means = torch.nn.Parameter(means)
        self.log_std = torch.nn.Parameter(torch.full((components, self.dim), math.log(init_std), dtype=torch.float64))
        self.register_buffer("alive", torch.ones(components, dtype=torch.bool))
        self.register_buffer("credit_return", torch.zeros(components, dtype=torch.float64))
        self.register_buffer("credit_weight", torch.zeros(components, dtype=torch.float64))
        self.register_buffer("next_prune", torch.tensor(self.prune_every, dtype=torch.int64))
        # log |dz/dx| of the affine map to normalized coordinates
        self._log_jac = float(np.sum(np.log(2.0 / (high - low))))
        self._low_np, self._high_np = low, high
        self.to(dev)

    @property
    def device(self) -> torch.device:
        """The device of the mixture's tensors."""
        return self.means.device

    def _randn(self, n: int, generator: torch.Generator | None) -> torch.Tensor:
        z = torch.randn(n, self.dim, generator=generator, dtype=torch.float64, device=generator_device(generator))
        return z.to(self.device)

    def _randint(self, high: int, n: int, generator: torch.Generator | None) -> torch.Tensor:
        return torch.randint(0, high, (n,), generator=generator, device=generator_device(generator)).to(self.device)

    # -- coordinates --------------------------------------------------------------------------
    def to_unit(self, designs: Sequence[Design]) -> torch.Tensor:
        """Designs in normalized coordinates, shape ``(n, D)``."""
        x = np.stack([np.asarray(d, dtype=np.float64).reshape(-1) for d in designs])
        x = torch.as_tensor(x, device=self.device)
        return 2.0 * (x - self.low) / (self.high - self.low) - 1.0

    def from_unit(self, z: torch.Tensor) -> list[np.ndarray]:
        """Normalized coordinates back to designs (clipped into the bounds)."""
        x = self.low + (z.clamp(-1.0, 1.0) + 1.0) * 0.5 * (self.high - self.low)
        return [np.minimum(np.maximum(row, self._low_np), self._high_np) for row in to_numpy(x)]

    @property
    def num_alive(self) -> int:
        """Number of components that have not been pruned."""
        return int(self.alive.sum())

    def component_log_prob(self, z: torch.Tensor) -> torch.Tensor:
        """``log w_k + log N(z; mu_k, sigma_k)`` for every design and component, shape ``(n, K)``.

        Pruned components get ``-inf``.
        """
        std = self.log_std.exp()
        diff = (z[:, None, :] - self.means[None]) / std[None]
        comp = -0.5 * (diff**2).sum(-1) - self.log_std.sum(-1)[None] - 0.5 * self.dim * math.log(2 * math.pi)
        log_w = torch.where(self.alive, -math.log(self.num_alive), -math.inf).to(comp.dtype)
        return comp + log_w[None]

    # -- DesignDistribution -------------------------------------------------------------------
    def _log_prob(self, designs: list[Design]) -> torch.Tensor:
        z = self.to_unit(designs)
        return torch.logsumexp(self.component_log_prob(z), dim=1) + self._log_jac

    def _sample(self, n: int, generator: torch.Generator | None) -> tuple[list[Design], torch.Tensor]:
        alive = torch.nonzero(self.alive).reshape(-1)
        pick = alive[self._randint(len(alive), n, generator)]
        mean, std = self.means[pick], self.log_std[pick].exp()
        z = mean + std * self._randn(n, generator)
        # Resample coordinates outside the box (exact truncation per coordinate of a diagonal
        # Gaussian), then clip whatever is left after a few tries.
        for _ in range(20):
            bad = (z < -1) | (z > 1)
            if not bool(bad.any()):
                break
            fresh = mean + std * self._randn(n, generator)
            z = torch.where(bad, fresh, z)
        designs = self.from_unit(z)
        return designs, self._log_prob(designs)

    def _mode(self) -> Design:
        # Mean-shift fixed point from every alive mean; keep the densest point.
        alive = torch.nonzero(self.alive).reshape(-1)
        z = self.means[alive].detach().clone().clamp(-1, 1)
        prec = (-2 * self.log_std.detach()).exp()
        for _ in range(100):
            resp = torch.softmax(self.component_log_prob(z), dim=1)  # (m, K)
            w = resp[:, :, None] * prec[None]
            z_new = ((w * self.means.detach()[None]).sum(1) / w.sum(1)).clamp(-1, 1)
            if torch.allclose(z_new, z, atol=1e-9):
                break
            z = z_new
        dens = torch.logsumexp(self.component_log_prob(z), dim=1)
        return self.from_unit(z[int(torch.argmax(dens))][None])[0]

    def _entropy(self) -> float:
        """Monte-Carlo estimate ``-E[log p(x)]`` over 2048 samples from a fixed generator."""
        gen = torch.Generator().manual_seed(12345)
        alive = torch.nonzero(self.alive).reshape(-1)
        pick = alive[self._randint(len(alive), 2048, gen)]
        noise = self._randn(2048, gen)
        z = self.means[pick] + self.log_std[pick].exp() * noise
        logp = torch.logsumexp(self.component_log_prob(z), dim=1) + self._log_jac
        return float(-logp.mean())

    def update(self, designs: Sequence[Design], returns: Sequence[float]) -> dict[str, float]:
        """Score-function step (see the base class), then credit each component with the returns."""
        metrics = super().update(designs, returns)
        with torch.no_grad():
            r = torch.as_tensor(np.asarray(returns, dtype=np.float64), device=self.device)
            resp = torch.softmax(self.component_log_prob(self.to_unit(list(designs))), dim=1)
            self.credit_return += (resp * r[:, None]).sum(0)
            self.credit_weight += resp.sum(0)
        metrics["dist_components"] = float(self.num_alive)
        mean, std = self.design_mean_std()
        metrics["design_mean"] = mean.tolist()
        metrics["design_std"] = std.tolist()
        return metrics

    def design_mean_std(self) -> tuple[np.ndarray, np.ndarray]:
        """Mean and standard deviation of each design parameter under the mixture (design units).

        Ignores the clipping at the bounds; this is what the thesis's figure 3.3 plots over training.
        """
        with torch.no_grad():
            alive = self.alive
            mu, var = self.means[alive], (2 * self.log_std[alive]).exp()
            m = mu.mean(0)
            v = (var + mu**2).mean(0) - m**2
            half = (self.high - self.low) / 2
            return to_numpy(self.low + (m + 1) * half), to_numpy(v.clamp_min(0).sqrt() * half)

    def optimizer(self) -> torch.optim.Optimizer:
        """Natural-gradient SGD over means and log-stds (see :class:`NaturalGradientSGD`)."""
        if self._optimizer is None:
            self._optimizer = NaturalGradientSGD(self, self.lr)
        return self._optimizer

    def _after_update(self) -> None:
        with torch.no_grad():
            self.log_std.clamp_(min=math.log(self.min_std), max=math.log(2.0))
            self.means.clamp_(-1.0, 1.0)

    # -- pruning ------------------------------------------------------------------------------
    def component_scores(self) -> np.ndarray:
        """Mean credited return of each component since the last pruning (NaN: pruned or uncredited)."""
        w = to_numpy(self.credit_weight)
        score = np.where(w > 1e-9, to_numpy(self.credit_return) / np.maximum(w, 1e-12), np.nan)
        return np.where(to_numpy(self.alive), score, np.nan)

    def prune(self, scores: Sequence[float] | None = None, count: int | None = None) -> list[int]:
        """Remove the lowest-scoring components.

        Args:
            scores: One score per component (higher is better); defaults to :meth:`component_scores`.
                Alive components without a score are removed first.
            count: How many to remove (default ``prune_count``); at least ``min_components`` stay.

        Returns:
            Indices of the removed components.
        """
        scores = self.component_scores() if scores is None else np.asarray(scores, dtype=np.float64)
        if scores.shape != (self.alive.numel(),):
            raise ValueError(f"prune needs one score per component ({self.alive.numel()}), got {scores.shape}")
        count = self.prune_count if count is None else int(count)
        count = max(0, min(count, self.num_alive - self.min_components))
        alive = np.flatnonzero(to_numpy(self.alive))
        order = alive[np.argsort(np.where(np.isnan(scores[alive]), -np.inf, scores[alive]), kind="stable")]
        removed = [int(i) for i in order[:count]]
        with torch.no_grad():
            for i in removed:
                self.alive[i] = False
            self.credit_return.zero_()
            self.credit_weight.zero_()
        return removed

    def on_env_steps(self, total_steps: int) -> dict[str, Any]:
        """Tell the distribution how many environment steps the run has taken; prunes when due.

        Pruning happens at every multiple of ``prune_every``, only if some update has credited the
        components since the last pruning (so nothing is pruned during the warm-up).

        Returns:
            ``{"pruned": [...], "components": n}`` when it pruned, else an empty dict.
        """
        if self.prune_every <= 0 or int(total_steps) < int(self.next_prune):
            return {}
        while int(self.next_prune) <= int(total_steps):
            self.next_prune += self.prune_every
        if float(self.credit_weight.sum()) <= 0:
            return {}
        removed = self.prune()
        return {"pruned": removed, "components": self.num_alive}
