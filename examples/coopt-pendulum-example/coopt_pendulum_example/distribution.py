"""The design distribution: a diagonal Gaussian over the box, squashed into the bounds."""

from __future__ import annotations

import math

import numpy as np
import torch

from coopt_core import BoxDesignSpace, Design, DesignDistribution


class SquashedGaussian(DesignDistribution):
    """``design = low + (high - low) * sigmoid(z)``, ``z ~ N(mu, diag(sigma²))``.

    Args:
        space: A box design space.
        lr: Learning rate of the score-function update.
        init_std: Initial standard deviation of ``z``.
    """

    accepts = ("pendulum",)

    def __init__(self, space: BoxDesignSpace, lr: float = 0.05, init_std: float = 1.0) -> None:
        super().__init__(space, lr=lr)
        self.box = space
        self.mu = torch.nn.Parameter(torch.zeros(space.dim))
        self.log_std = torch.nn.Parameter(torch.full((space.dim,), math.log(init_std)))
        self.low = torch.as_tensor(space.low, dtype=torch.float32)
        self.width = torch.as_tensor(space.high - space.low, dtype=torch.float32)

    def _to_z(self, designs: list[Design]) -> torch.Tensor:
        x = torch.as_tensor(np.stack(designs), dtype=torch.float32)
        u = ((x - self.low) / self.width).clamp(1e-5, 1 - 1e-5)
        return torch.log(u) - torch.log1p(-u)

    def _sample(self, n: int, generator: torch.Generator | None) -> tuple[list[Design], torch.Tensor]:
        z = self.mu + self.log_std.exp() * torch.randn(n, self.box.dim, generator=generator)
        x = self.low + self.width * torch.sigmoid(z)
        designs = [np.clip(row.double().numpy(), self.box.low, self.box.high) for row in x]
        return designs, self._log_prob(designs)

    def _log_prob(self, designs: list[Design]) -> torch.Tensor:
        z = self._to_z(designs)
        normal = torch.distributions.Normal(self.mu, self.log_std.exp())
        # density of the design itself: N(z) times |dz/dx|
        log_jac = -(torch.log(self.width) + torch.nn.functional.logsigmoid(z) + torch.nn.functional.logsigmoid(-z))
        return (normal.log_prob(z) + log_jac).sum(-1)

    def _mode(self) -> Design:
        return (self.low + self.width * torch.sigmoid(self.mu)).double().numpy()

    def _entropy(self) -> float:
        return float(torch.distributions.Normal(self.mu, self.log_std.exp()).entropy().sum())
