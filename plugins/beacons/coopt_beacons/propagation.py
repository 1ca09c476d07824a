"""The RF propagation model of eq. 2.4-2.5 (simulator ``rf_propagation``) and the task ``localization``.

``P_l(v) = P0 r^-zeta beta^o`` is the power received at ``v`` from a beacon at ``l`` (``r`` the
distance, clamped below at ``min_distance``; ``o`` the number of walls crossed, counted on the fly).
The measurement on channel ``c`` is the saturated power of the superposition of the beacons on that
channel, with random phases and receiver noise::

    s_c = min(tau, (e1 + sum_l I_lc sqrt(P_l) cos phi_l)^2 + (e2 + sum_l I_lc sqrt(P_l) sin phi_l)^2)

With relaxed assignments ``I~_l = softmax(alpha w_l)`` in place of the one-hot ``I_l`` the same
expression is the distributional model used for training, differentiable in ``I~``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch

from coopt_beacons.floorplan import FloorPlan
from coopt_beacons.geometry import count_crossings
from coopt_core.design_space import DesignSpace
from coopt_core.device import generator_device
from coopt_core.errors import ConfigError, IncompatibleComponentsError
from coopt_core.simulator import DifferentiableSimulator
from coopt_core.task import Task


class RFSignalModel(torch.nn.Module):
    """Differentiable RF measurements over one floor plan's candidate beacon locations.

    Args:
        plan: The floor plan.
        channels: Number of channels C.
        p0: Transmit power ``P0``.
        zeta: Distance exponent.
        beta: Attenuation factor per wall crossed.
        noise_var: Receiver noise variance (per quadrature component).
        tau: Saturation threshold.
        min_distance: Lower clamp of the beacon-receiver distance (map units).
        prune_below: In relaxed mode, locations whose largest channel probability is below this
            are left out of the sums (their contribution is below the noise by many orders of
            magnitude); 0 keeps every location (exact).

    The model computes on the device of its buffers (``model.to(device)``); phases, noise and
    locations are drawn on the generator's device (the run's CPU generator) and moved there, so a
    seed gives the same measurements on every device.
    """

    def __init__(
        self,
        plan: FloorPlan,
        channels: int,
        p0: float = 6.25e-4,
        zeta: float = 2.0,
        beta: float = math.exp(-1.0),
        noise_var: float = 1e-4,
        tau: float = 1.0,
        min_distance: float = 1e-3,
        prune_below: float = 0.0,
    ) -> None:
        super().__init__()
        self.plan = plan
        self.channels = int(channels)
        self.p0, self.zeta, self.beta = float(p0), float(zeta), float(beta)
        self.noise_std = math.sqrt(float(noise_var))
        self.tau, self.min_distance, self.prune_below = float(tau), float(min_distance), float(prune_below)
        self.register_buffer("beacon_xy", torch.as_tensor(plan.candidate_locations(), dtype=torch.float32))
        self.register_buffer("walls", torch.as_tensor(plan.interior_walls(), dtype=torch.float32).reshape(-1, 4))
        width, height = plan.extent
        self.register_buffer("extent", torch.tensor([width, height], dtype=torch.float32))

    @property
    def num_locations(self) -> int:
        """Number of candidate beacon locations L."""
        return int(self.beacon_xy.shape[0])

    def sample_locations(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """``n`` receiver locations drawn uniformly over the map, ``(n, 2)``."""
        u = torch.rand(n, 2, generator=generator, dtype=self.extent.dtype, device=generator_device(generator))
        return u.to(self.extent.device) * self.extent

    @torch.no_grad()
    def amplitudes(self, locations: torch.Tensor, beacon_index: torch.Tensor | None = None) -> torch.Tensor:
        """``sqrt(P_l(v))`` for the chosen beacons (all by default) at each location, ``(K, B)``."""
        xy = self.beacon_xy if beacon_index is None else self.beacon_xy[beacon_index]
        locations = locations.to(xy.dtype)
        crossings = count_crossings(xy, locations, self.walls)
        dist = torch.cdist(xy, locations).clamp_min(self.min_distance)
        log_amp = 0.5 * math.log(self.p0) - 0.5 * self.zeta * dist.log()
        if self.beta != 1.0:
            log_amp = log_amp + (0.5 * math.log(self.beta)) * crossings.to(xy.dtype)
        return log_amp.exp()

    def measure(
        self, amplitudes: torch.Tensor, weights: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """Sample measurements from amplitudes ``(K, B)`` and channel weights ``(K, C)``; ``(B, C)``.

        Phases are drawn per receiver and beacon, noise per receiver and channel.
        """
        n_b = amplitudes.shape[1]
        dtype = weights.dtype
        amp_t = amplitudes.t().to(dtype)
        on = generator_device(generator)
        phase = torch.rand(amp_t.shape, generator=generator, dtype=dtype, device=on).to(amp_t.device) * (2.0 * math.pi)
        real = (amp_t * torch.cos(phase)) @ weights
        imag = (amp_t * torch.sin(phase)) @ weights
        if self.noise_std > 0:
            noise = torch.randn(2, n_b, weights.shape[1], generator=generator, dtype=dtype, device=on)
            noise = noise.to(amp_t.device) * self.noise_std
            real = real + noise[0]
            imag = imag + noise[1]
        return torch.clamp(real * real + imag * imag, max=self.tau)

    def forward(
        self, probs: torch.Tensor, locations: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """Measurements at ``locations`` under (relaxed) assignments ``probs`` of shape ``(L, C + 1)``.

        Column 0 of ``probs`` is "no beacon". The output ``(B, C)`` is differentiable in ``probs``.
        """
        if probs.shape != (self.num_locations, self.channels + 1):
            raise ValueError(
                f"probs must have shape ({self.num_locations}, {self.channels + 1}); got {tuple(probs.shape)}"
            )
        weights = probs[:, 1:]
        index = None
        if self.prune_below > 0:
            keep = weights.detach().amax(dim=1) >= self.prune_below
            if not bool(keep.all()):
                index = torch.nonzero(keep).reshape(-1)
                weights = weights[index]
        amps = self.amplitudes(locations, index)
        return self.measure(amps, weights, generator)

    def signals_hard(
        self, allocation: np.ndarray | torch.Tensor, locations: torch.Tensor, generator: torch.Generator | None = None,
        samples: int = 1,
    ) -> torch.Tensor:
        """Measurements under a hard allocation (only the placed beacons are simulated).

        Args:
            allocation: ``(L,)`` ints, 0 = none, c = channel c.
            locations: ``(B, 2)`` receiver locations.
            generator: Source of phases and noise.
            samples: Independent samples per location (the geometry is computed once).

        Returns:
            ``(samples, B, C)`` measurements.
        """
        dev = self.beacon_xy.device
        alloc = torch.as_tensor(np.asarray(allocation), dtype=torch.int64, device=dev)
        index = torch.nonzero(alloc).reshape(-1)
        dtype = self.beacon_xy.dtype
        if index.numel() == 0:
            amps = torch.zeros(0, locations.shape[0], dtype=dtype, device=dev)
            weights = torch.zeros(0, self.channels, dtype=dtype, device=dev)
        else:
            amps = self.amplitudes(locations, index)
            weights = torch.nn.functional.one_hot(alloc[index] - 1, self.channels).to(dtype)
        with torch.no_grad():
            return torch.stack([self.measure(amps, weights, generator) for _ in range(int(samples))])


def _check_range(name: str, value: float, low: float, high: float, low_open: bool = False) -> None:
    ok = (low < value if low_open else low <= value) and value <= high and math.isfinite(value)
    if not ok:
        bracket = "(" if low_open else "["
        raise ConfigError(f"sim.{name} must be in {bracket}{low:g}, {high:g}]; got {value!r}.")


class RFPropagation(DifferentiableSimulator):
    """RF beacon signals with distance and wall attenuation, phases, noise and saturation (eq. 2.4-2.5).

    Args:
        p0: Transmit power ``P0`` (paper: 6.25e-4).
        zeta: Distance exponent ``zeta`` (paper: 2).
        wall_attenuation: ``-ln beta``, the attenuation per wall in nepers (paper: 1; low attenuation 0.2).
        beta: The attenuation factor itself; overrides ``wall_attenuation`` when given.
        noise_var: Receiver noise variance ``sigma^2`` (paper: 1e-4; high noise 2.5e-4).
        tau: Saturation threshold (paper: 1).
        min_distance: Distance clamp in map units (paper: 0.001).
        prune_below: Relaxed-mode pruning threshold of :class:`RFSignalModel` (0 = exact).
    """

    accepts: ClassVar[tuple[str, ...]] = ("beacon_allocation",)
    tasks: ClassVar[tuple[str, ...]] = ("localization",)

    def __init__(
        self,
        p0: float = 6.25e-4,
        zeta: float = 2.0,
        wall_attenuation: float = 1.0,
        beta: float | None = None,
        noise_var: float = 1e-4,
        tau: float = 1.0,
        min_distance: float = 1e-3,
        prune_below: float = 1e-7,
    ) -> None:
        _check_range("p0", float(p0), 0.0, 1e6, low_open=True)
        _check_range("zeta", float(zeta), 0.0, 10.0)
        _check_range("wall_attenuation", float(wall_attenuation), 0.0, 50.0)
        if beta is not None:
            _check_range("beta", float(beta), 0.0, 1.0, low_open=True)
        _check_range("noise_var", float(noise_var), 0.0, 1.0)
        _check_range("tau", float(tau), 0.0, 1e6, low_open=True)
        _check_range("min_distance", float(min_distance), 0.0, 1.0, low_open=True)
        _check_range("prune_below", float(prune_below), 0.0, 0.01)
        self.params: dict[str, Any] = {
            "p0": float(p0), "zeta": float(zeta),
            "beta": float(beta) if beta is not None else math.exp(-float(wall_attenuation)),
            "noise_var": float(noise_var), "tau": float(tau), "min_distance": float(min_distance),
            "prune_below": float(prune_below),
        }

    def _make_model(self, space: DesignSpace, task: Task) -> RFSignalModel:
        from coopt_beacons.space import BeaconGridSpace

        if not isinstance(space, BeaconGridSpace) or not isinstance(space.plan, FloorPlan):
            raise IncompatibleComponentsError(
                f"Simulator 'rf_propagation' needs a beacon space with a floor plan (coopt_beacons.BeaconGridSpace); "
                f"'{space.name}' is a {type(space).__name__}."
            )
        return RFSignalModel(space.plan, int(space.channels), **self.params)


class LocalizationTask(Task):
    """Estimate the receiver's location from its measurements; holds the paper's evaluation protocol.

    Args:
        test_spacing: Spacing of the dense test grid in file units (paper: 4, starting at 1).
        samples_per_location: Noise/phase samples per test location (paper: 100).
        worst_case_block: Samples per block of the worst-case RMSE (paper: 20).
        failure_thresholds: Error distances (map units) of the failure rates (paper: 0.1, 0.2).
    """

    def __init__(
        self,
        test_spacing: float = 4.0,
        samples_per_location: int = 100,
        worst_case_block: int = 20,
        failure_thresholds: Sequence[float] = (0.1, 0.2),
    ) -> None:
        if not float(test_spacing) > 0:
            raise ConfigError(f"task.test_spacing must be positive (paper: 4); got {test_spacing!r}.")
        if int(samples_per_location) < 1 or int(worst_case_block) < 1:
            raise ConfigError("task.samples_per_location and task.worst_case_block must be positive integers.")
        if int(samples_per_location) % int(worst_case_block):
            raise ConfigError(
                f"task.samples_per_location ({samples_per_location}) must be a multiple of "
                f"task.worst_case_block ({worst_case_block}), as in the paper (100 and 20)."
            )
        thresholds = [float(t) for t in failure_thresholds]
        if not thresholds or any(t <= 0 for t in thresholds):
            raise ConfigError(f"task.failure_thresholds must be positive distances; got {list(failure_thresholds)!r}.")
        super().__init__(
            test_spacing=float(test_spacing), samples_per_location=int(samples_per_location),
            worst_case_block=int(worst_case_block), failure_thresholds=thresholds,
        )
        self.test_spacing = float(test_spacing)
        self.samples_per_location = int(samples_per_location)
        self.worst_case_block = int(worst_case_block)
        self.failure_thresholds = thresholds
