"""Running mean/variance estimates for observation and return normalization."""

from __future__ import annotations

import torch


class RunningMeanStd(torch.nn.Module):
    """Per-entry running mean and variance (Chan et al.'s parallel update), with optional masks.

    Padded observation entries (mask False) do not count toward their entry's statistics, so a
    batch of designs with different observation sizes normalizes each real entry correctly.

    Args:
        shape: Shape of one sample (``()`` for scalars).
        epsilon: Initial pseudo-count, which keeps the first variance finite.
    """

    def __init__(self, shape: tuple[int, ...] | int = (), epsilon: float = 1e-4) -> None:
        super().__init__()
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        self.register_buffer("mean", torch.zeros(shape, dtype=torch.float64))
        self.register_buffer("var", torch.ones(shape, dtype=torch.float64))
        self.register_buffer("count", torch.full(shape, float(epsilon), dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Add a batch ``x`` of shape ``(n, *shape)``; ``mask`` (same shape) selects real entries."""
        x = x.to(torch.float64)
        w = torch.ones_like(x) if mask is None else mask.to(torch.float64).expand_as(x)
        n = w.sum(0)
        safe_n = n.clamp_min(1.0)
        b_mean = (w * x).sum(0) / safe_n
        b_var = (w * (x - b_mean) ** 2).sum(0) / safe_n
        total = self.count + n
        delta = b_mean - self.mean
        new_mean = self.mean + delta * n / total
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        has = n > 0
        self.mean.copy_(torch.where(has, new_mean, self.mean))
        self.var.copy_(torch.where(has, m2 / total, self.var))
        self.count.copy_(torch.where(has, total, self.count))

    def std(self, eps: float = 1e-8) -> torch.Tensor:
        """Standard deviation (float32)."""
        return (self.var + eps).sqrt().float()

    def normalize(self, x: torch.Tensor, clip: float = 10.0) -> torch.Tensor:
        """``(x - mean) / std`` clipped to ``[-clip, clip]`` (float32)."""
        return ((x - self.mean.float()) / self.std()).clamp(-clip, clip)
