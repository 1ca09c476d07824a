"""The design distribution ``softmax_relaxation``: relaxed beacon assignments ``softmax(alpha w_l)``.

Schedules run on the *schedule time* ``t`` that the training algorithm sets with :meth:`set_time`
(the paper's iteration count; a shorter run compresses it, see ``end_to_end``):

- temperature ``alpha(t) = alpha0 (1 + gamma t^2)`` until ``hard_after``, then the hard argmax;
- regulariser weight ``lambda(t)``: ``lam`` fixed, or annealed as ``lam * lam_decay ** floor(t / lam_every)``.

The regulariser is ``lambda * E[number of beacons] / L`` (the reference implementation's
normalisation; the thesis's eq. 2.6 penalises the beacons, its index is a typo).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
import torch

from coopt_core.design_space import Design, DesignSpace
from coopt_core.device import generator_device, resolve_device, to_numpy
from coopt_core.distribution import DesignDistribution
from coopt_core.errors import ConfigError

LAMBDA_SCHEDULES = ("fixed", "annealed")


class SoftmaxRelaxation(DesignDistribution):
    """Independent categorical assignments per location, relaxed by a tempered softmax.

    Args:
        space: A ``beacon_allocation`` space (it provides L and C).
        alpha0: Initial temperature ``alpha0`` (paper: 1).
        gamma: Quadratic growth ``gamma`` of the temperature (paper: 1.25e-9 per iteration^2).
        hard_after: Schedule time of the switch to the hard argmax (paper: 900k).
        lam: Regulariser weight ``lambda`` (paper: fixed values in [0, 0.2]; annealed from 0.2).
        lam_schedule: ``"fixed"`` or ``"annealed"``.
        lam_decay: Factor of each annealing step (paper: 0.25).
        lam_every: Schedule time between annealing steps (paper: 100k).
        init_std: Standard deviation of the initial weights ``w`` (around 0).
        lr: Learning rate of the generic score-function update (unused by ``end_to_end``).
        device: Where the weights live (``auto``, ``cpu``, ``cuda``, ``cuda:N``); None: the run's
            ``device`` (the CPU outside a run). ``end_to_end`` keeps them on its own device. Initial
            weights and samples are drawn on the generator's device and moved.
    """

    accepts: ClassVar[tuple[str, ...]] = ("beacon_allocation",)

    def __init__(
        self,
        space: DesignSpace,
        alpha0: float = 1.0,
        gamma: float = 1.25e-9,
        hard_after: float = 900_000,
        lam: float = 0.2,
        lam_schedule: str = "annealed",
        lam_decay: float = 0.25,
        lam_every: float = 100_000,
        init_std: float = 0.01,
        lr: float = 0.01,
        device: str | None = None,
    ) -> None:
        super().__init__(space, lr=lr, baseline_decay=0.9)
        if lam_schedule not in LAMBDA_SCHEDULES:
            from coopt_core.errors import did_you_mean

            raise ConfigError(
                f"distribution.lam_schedule '{lam_schedule}' is unknown.{did_you_mean(lam_schedule, LAMBDA_SCHEDULES)} "
                f"Valid options: 'fixed', 'annealed'."
            )
        for label, value, ok, rule in (
            ("alpha0", alpha0, alpha0 > 0, "> 0"), ("gamma", gamma, gamma >= 0, ">= 0"),
            ("hard_after", hard_after, hard_after >= 0, ">= 0"), ("lam", lam, lam >= 0, ">= 0"),
            ("lam_decay", lam_decay, 0 < lam_decay <= 1, "in (0, 1]"), ("lam_every", lam_every, lam_every > 0, "> 0"),
            ("init_std", init_std, init_std >= 0, ">= 0"),
        ):
            if not ok or not math.isfinite(value):
                from coopt_core.errors import shown

                raise ConfigError(f"distribution.{label}={shown(value)} is out of range: it must be {rule} and "
                                  "finite.")
        self.alpha0, self.gamma, self.hard_after = float(alpha0), float(gamma), float(hard_after)
        self.lam0, self.lam_schedule = float(lam), lam_schedule
        self.lam_decay, self.lam_every = float(lam_decay), float(lam_every)
        self.num_locations = int(space.num_locations)  # type: ignore[attr-defined]
        self.channels = int(space.channels)  # type: ignore[attr-defined]
        self.init_std = float(init_std)
        self.w = torch.nn.Parameter(torch.zeros(self.num_locations, self.channels + 1))
        self.register_buffer("t", torch.zeros((), dtype=torch.float64))
        self.to(resolve_device(device))

    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """Draw the initial weights ``w ~ N(0, init_std^2)``."""
        with torch.no_grad():
            draw = torch.randn(self.w.shape, generator=generator, device=generator_device(generator))
            self.w.copy_(draw * self.init_std)

    # -- schedules --------------------------------------------------------------------------
    def set_time(self, t: float) -> None:
        """Set the schedule time (the paper's iteration count)."""
        self.t.fill_(float(t))

    @property
    def hard(self) -> bool:
        """Whether the schedule has switched to the hard argmax."""
        return float(self.t) >= self.hard_after

    def alpha(self, t: float | None = None) -> float:
        """Temperature at schedule time ``t`` (default: the current time); inf once hard."""
        t = float(self.t) if t is None else float(t)
        return math.inf if t >= self.hard_after else self.alpha0 * (1.0 + self.gamma * t * t)

    def lam(self, t: float | None = None) -> float:
        """Regulariser weight at schedule time ``t``."""
        t = float(self.t) if t is None else float(t)
        if self.lam_schedule == "fixed":
            return self.lam0
        return self.lam0 * self.lam_decay ** math.floor(t / self.lam_every)

    def probs(self, alpha: float | None = None) -> torch.Tensor:
        """Assignment probabilities ``(L, C + 1)``: ``softmax(alpha w)``, one-hot argmax at alpha = inf."""
        a = self.alpha() if alpha is None else float(alpha)
        if math.isinf(a):
            return torch.nn.functional.one_hot(self.w.detach().argmax(1), self.channels + 1).to(self.w.dtype)
        return torch.softmax(a * self.w, dim=1)

    def expected_beacons(self, probs: torch.Tensor | None = None) -> torch.Tensor:
        """Expected number of placed beacons ``sum_l (1 - p_l0)``."""
        p = self.probs() if probs is None else probs
        return (1.0 - p[:, 0]).sum()

    def regularizer(self, probs: torch.Tensor | None = None) -> torch.Tensor:
        """``lambda(t) * E[beacons] / L``."""
        return self.lam() * self.expected_beacons(probs) / self.num_locations

    # -- DesignDistribution -------------------------------------------------------------------
    def _logits(self) -> torch.Tensor:
        a = self.alpha()
        return self.w * (a if math.isfinite(a) else 1e6)

    def _sample(self, n: int, generator: torch.Generator | None) -> tuple[list[Design], torch.Tensor]:
        probs = torch.softmax(self._logits(), dim=1)
        on = generator_device(generator)
        idx = torch.multinomial(probs.to(on), n, replacement=True, generator=generator).t()  # (n, L)
        designs = [to_numpy(row).astype(np.int64) for row in idx]
        return designs, self._log_prob(designs)

    def _log_prob(self, designs: list[Design]) -> torch.Tensor:
        logp = torch.log_softmax(self._logits(), dim=1)
        idx = torch.as_tensor(np.stack(designs), dtype=torch.int64, device=self.w.device)
        return logp.gather(1, idx.t()).sum(0)

    def _mode(self) -> Design:
        return to_numpy(self.w.argmax(1)).astype(np.int64)

    def _entropy(self) -> torch.Tensor:
        logp = torch.log_softmax(self._logits(), dim=1)
        return -(logp.exp() * logp).sum()

    def summary(self) -> dict[str, Any]:
        """Scalars describing the current state (for metrics)."""
        with torch.no_grad():
            p = self.probs()
            return {
                "alpha": self.alpha() if not self.hard else float("inf"),
                "lambda": self.lam(),
                "expected_beacons": float(self.expected_beacons(p)),
                "mode_beacons": int(np.count_nonzero(self._mode())),
                "entropy": float(self._entropy()),
            }
