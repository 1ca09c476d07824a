"""Design distributions: learnable beliefs about which designs perform well."""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch

from coopt_core.design_space import Design, DesignSpace
from coopt_core.errors import IncompatibleComponentsError


class DesignDistribution(torch.nn.Module, abc.ABC):
    """A distribution over the designs of one space, with learnable parameters.

    Score-function updates (the thesis's eq. 3.3) come for free: :meth:`update` maximizes
    ``E[(R - b) log p(design)]`` with a moving-average baseline ``b``. Distributions trained by
    gradient through a differentiable simulator instead expose their relaxed samples and let the
    algorithm step their parameters.

    Args:
        space: The design space.
        lr: Learning rate of the built-in score-function update.
        baseline_decay: Decay of the moving-average return baseline (0 disables the baseline).

    Attributes:
        accepts: Design kinds this distribution works with; empty means any.
        name: The registered name (set by the registry).
    """

    accepts: ClassVar[tuple[str, ...]] = ()
    name: str = ""
    baseline: torch.Tensor
    baseline_ready: torch.Tensor

    def __init__(self, space: DesignSpace, lr: float = 0.01, baseline_decay: float = 0.9) -> None:
        super().__init__()
        if self.accepts and space.kind not in self.accepts:
            raise IncompatibleComponentsError(
                f"Design distribution '{self.name or type(self).__name__}' works with designs of kind "
                f"{', '.join(repr(k) for k in self.accepts)}; space '{space.name}' produces '{space.kind}'."
            )
        self.space = space
        self.lr = float(lr)
        self.baseline_decay = float(baseline_decay)
        self.register_buffer("baseline", torch.zeros(()))
        self.register_buffer("baseline_ready", torch.zeros((), dtype=torch.bool))
        self._optimizer: torch.optim.Optimizer | None = None

    # -- public API -------------------------------------------------------------------------
    def sample(self, n: int, generator: torch.Generator | None = None) -> tuple[list[Design], torch.Tensor]:
        """Draw ``n`` designs and their log-probabilities (densities for continuous spaces)."""
        if int(n) < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        with torch.no_grad():
            designs, logp = self._sample(int(n), generator)
        return [self.space.validate(d) for d in designs], logp

    def log_prob(self, designs: Sequence[Design]) -> torch.Tensor:
        """Differentiable log-probabilities of ``designs``, shape ``(len(designs),)``."""
        return self._log_prob([self.space.validate(d) for d in designs])

    def mode(self) -> Design:
        """The most likely design."""
        with torch.no_grad():
            return self.space.validate(self._mode())

    def entropy(self) -> float:
        """Entropy of the distribution (nats; differential entropy or an estimate for continuous spaces)."""
        with torch.no_grad():
            return float(self._entropy())

    def on_env_steps(self, env_steps: int) -> dict[str, Any]:
        """Called by the co-optimization loop after each iteration with the env steps so far, for
        schedules that follow training progress (pruning a mixture, annealing an entropy target).

        Returns:
            Metrics to log; the default does nothing and returns ``{}``.
        """
        return {}

    def update(self, designs: Sequence[Design], returns: Sequence[float]) -> dict[str, float]:
        """One score-function step toward designs with high returns.

        Args:
            designs: Designs that were evaluated.
            returns: Their returns (higher is better).

        Returns:
            Metrics of the step (loss, baseline).
        """
        if len(designs) != len(returns) or not len(designs):
            raise ValueError("update needs one return per design and at least one design")
        r = torch.as_tensor(np.asarray(returns, dtype=np.float32), device=self.baseline.device)
        if self.baseline_decay > 0:
            if not bool(self.baseline_ready):
                self.baseline.fill_(float(r.mean()))
                self.baseline_ready.fill_(True)
            advantage = r - self.baseline
            self.baseline.mul_(self.baseline_decay).add_((1 - self.baseline_decay) * r.mean())
        else:
            advantage = r
        scale = advantage.abs().mean().clamp_min(1e-8) if len(r) > 1 else torch.ones(())
        loss = -(advantage / scale * self.log_prob(designs)).mean()
        opt = self.optimizer()
        if opt is None:
            return {}
        opt.zero_grad()
        loss.backward()
        opt.step()
        self._after_update()
        return {"dist_loss": float(loss.detach()), "dist_baseline": float(self.baseline)}

    def optimizer(self) -> torch.optim.Optimizer | None:
        """The optimizer of this distribution's parameters (Adam by default), created once; None without parameters."""
        if self._optimizer is None and any(True for _ in self.parameters()):
            self._optimizer = torch.optim.Adam(self.parameters(), lr=self.lr)
        return self._optimizer

    def full_state(self) -> dict[str, Any]:
        """Parameters, buffers and optimizer state, for checkpoints."""
        opt = self.optimizer()
        return {"module": self.state_dict(), "optimizer": opt.state_dict() if opt is not None else {}}

    def load_full_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`full_state`."""
        self.load_state_dict(state["module"])
        opt = self.optimizer()
        if opt is not None:
            opt.load_state_dict(state["optimizer"])

    # -- to implement -----------------------------------------------------------------------
    @abc.abstractmethod
    def _sample(self, n: int, generator: torch.Generator | None) -> tuple[list[Design], torch.Tensor]: ...

    @abc.abstractmethod
    def _log_prob(self, designs: list[Design]) -> torch.Tensor: ...

    @abc.abstractmethod
    def _mode(self) -> Design: ...

    @abc.abstractmethod
    def _entropy(self) -> torch.Tensor | float: ...

    def _after_update(self) -> None:
        """Hook after each update (clamp variances, prune components, ...)."""


class UniformDistribution(DesignDistribution):
    """The space's own sampler, with no learnable parameters (for baselines and warm-up)."""

    def __init__(self, space: DesignSpace, **kwargs: Any) -> None:
        super().__init__(space, **kwargs)
        self._rng = np.random.default_rng(0)

    def _sample(self, n: int, generator: torch.Generator | None) -> tuple[list[Design], torch.Tensor]:
        seed = int(torch.randint(0, 2**31 - 1, (1,), generator=generator))
        designs = self.space.sample(n, np.random.default_rng(seed))
        return designs, self._log_prob(designs)

    def _log_prob(self, designs: list[Design]) -> torch.Tensor:
        size = self.space.size()
        value = -float(np.log(size)) if size else 0.0
        return torch.full((len(designs),), value)

    def _mode(self) -> Design:
        return self.space.default()

    def _entropy(self) -> float:
        size = self.space.size()
        return float(np.log(size)) if size else float("nan")

    def update(self, designs: Sequence[Design], returns: Sequence[float]) -> dict[str, float]:
        return {}
