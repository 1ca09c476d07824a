"""The ``gibbs`` design distribution: p(w) ~ exp(beta R_w) over a finite space, beta set to an entropy target."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch

from coopt_core.design_space import Design, DesignSpace
from coopt_core.device import generator_device, resolve_device, to_numpy
from coopt_core.distribution import DesignDistribution
from coopt_core.errors import ConfigError, IncompatibleComponentsError


def entropy_of(beta: float, r: np.ndarray) -> float:
    """Entropy (nats) of softmax(beta r)."""
    z = beta * (r - r.max())
    p = np.exp(z)
    p /= p.sum()
    nz = p > 0
    return float(-(p[nz] * np.log(p[nz])).sum())


def beta_for_entropy(r: np.ndarray, target: float, beta_max: float = 1e8, iters: int = 200) -> float:
    """The ``beta >= 0`` with entropy of softmax(beta r) equal to ``target`` (bisection in log beta).

    Entropy falls monotonically from log N at beta = 0 toward log(#argmax) as beta grows; targets
    outside that range return the nearest end.
    """
    if target >= entropy_of(0.0, r) - 1e-12 or np.ptp(r) == 0:
        return 0.0
    if entropy_of(beta_max, r) >= target:
        return beta_max
    lo, hi = 0.0, 1.0
    while entropy_of(hi, r) > target:
        lo, hi = hi, hi * 4
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if entropy_of(mid, r) > target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return 0.5 * (lo + hi)


class GibbsDistribution(DesignDistribution):
    """Tabular Gibbs distribution over a finite design space (thesis algorithm 3).

    ``R_w`` is the latest return of design ``w`` (``initial_return`` until it is first evaluated).
    The entropy target is ``log N`` until ``decay_start`` env steps, then falls linearly to
    ``final_entropy`` at ``decay_end``; after each update (and at each ``on_env_steps`` call from
    the ``coopt`` algorithm) beta is solved for to hit the current target.

    Args:
        space: A finite design space.
        decay_start: Env steps of uniform sampling.
        decay_end: Env steps at which the target reaches ``final_entropy``.
        final_entropy: Final entropy target (nats).
        initial_return: ``R`` of designs not yet evaluated.
        device: Where the table lives (``auto``, ``cpu``, ``cuda``, ``cuda:N``); None: the run's
            ``device`` (the CPU outside a run). Designs are drawn on the generator's device.
    """

    accepts: ClassVar[tuple[str, ...]] = ()

    def __init__(self, space: DesignSpace, decay_start: int = 200_000, decay_end: int = 950_000,
                 final_entropy: float = 0.0, initial_return: float = 0.0, device: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__(space, **kwargs)
        if not space.is_finite:
            raise IncompatibleComponentsError(
                f"The 'gibbs' distribution needs a finite design space; '{space.name}' is not finite.")
        if not 0 <= decay_start < decay_end:
            raise ConfigError(f"distribution.decay_start ({decay_start}) must be >= 0 and < decay_end ({decay_end}).")
        self.designs = list(space.enumerate())
        self.n = len(self.designs)
        self.decay_start, self.decay_end = int(decay_start), int(decay_end)
        self.final_entropy = float(final_entropy)
        self.register_buffer("returns", torch.full((self.n,), float(initial_return), dtype=torch.float64))
        self.register_buffer("beta", torch.zeros((), dtype=torch.float64))
        self.register_buffer("env_steps", torch.zeros((), dtype=torch.int64))
        self.to(resolve_device(device))

    def target_entropy(self, env_steps: int) -> float:
        """The entropy target after ``env_steps`` steps."""
        hmax = float(np.log(self.n))
        if env_steps <= self.decay_start:
            return hmax
        frac = min(1.0, (env_steps - self.decay_start) / (self.decay_end - self.decay_start))
        return hmax + frac * (self.final_entropy - hmax)

    def probs(self) -> torch.Tensor:
        """Probabilities of every design, in the space's enumeration order."""
        return torch.softmax(self.beta * self.returns, dim=0)

    def _refit(self) -> None:
        r = to_numpy(self.returns)
        self.beta.fill_(beta_for_entropy(r, self.target_entropy(int(self.env_steps))))

    def _sample(self, n: int, generator: torch.Generator | None) -> tuple[list[Design], torch.Tensor]:
        p = self.probs()
        idx = torch.multinomial(p.to(generator_device(generator)), n, replacement=True, generator=generator)
        idx = idx.to(p.device)
        return [self.designs[int(i)] for i in idx], torch.log(p[idx]).float()

    def _log_prob(self, designs: list[Design]) -> torch.Tensor:
        idx = torch.as_tensor([self.space.index(d) for d in designs], device=self.returns.device)
        return torch.log(self.probs()[idx]).float()

    def _mode(self) -> Design:
        p = self.probs()
        best = torch.nonzero(p == p.max()).ravel()
        pick = best[torch.argmax(self.returns[best])]
        return self.designs[int(pick)]

    def _entropy(self) -> float:
        return entropy_of(float(self.beta), to_numpy(self.returns))

    def update(self, designs: Sequence[Design], returns: Sequence[float]) -> dict[str, float]:
        """Record the latest return of each design and re-solve beta."""
        if len(designs) != len(returns) or not len(designs):
            raise ValueError("update needs one return per design and at least one design")
        for d, r in zip(designs, returns):
            if np.isfinite(r):
                self.returns[self.space.index(d)] = float(r)
        self._refit()
        values, weights = self.weighted_returns()
        return {"gibbs_beta": float(self.beta), "gibbs_target_entropy": self.target_entropy(int(self.env_steps)),
                "weighted_return_values": values, "weighted_return_weights": weights,
                "design_return_max": float(self.returns.max())}

    def weighted_returns(self, bins: int = 48) -> tuple[list[float], list[float]]:
        """The designs' latest returns weighted by their probabilities, binned (thesis figure 5.5).

        Returns:
            The mean return of each non-empty bin and the bin's total probability (summing to 1).
        """
        r, p = to_numpy(self.returns), to_numpy(self.probs())
        edges = np.linspace(r.min(), r.max() + 1e-12, bins + 1)
        which = np.clip(np.searchsorted(edges, r, side="right") - 1, 0, bins - 1)
        mass = np.bincount(which, weights=p, minlength=bins)
        moment = np.bincount(which, weights=p * r, minlength=bins)
        keep = mass > 0
        return (moment[keep] / mass[keep]).tolist(), mass[keep].tolist()

    def on_env_steps(self, env_steps: int) -> dict[str, float]:
        """Advance the entropy schedule to ``env_steps`` (called by the ``coopt`` algorithm)."""
        self.env_steps.fill_(int(env_steps))
        self._refit()
        return {"gibbs_beta": float(self.beta)}

    def full_state(self) -> dict[str, Any]:
        return {"module": self.state_dict()}

    def load_full_state(self, state: dict[str, Any]) -> None:
        self.load_state_dict(state["module"])
