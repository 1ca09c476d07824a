"""The default design-conditioned policy: Gaussian actions from a tanh MLP over (obs, design features)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from torch import nn

from coopt_core.controller import Controller
from coopt_core.device import generator_device
from coopt_core.errors import ConfigError
from coopt_rl.normalizer import RunningMeanStd


def mlp(sizes: Sequence[int], out_gain: float, generator: torch.Generator | None = None) -> nn.Sequential:
    """Tanh MLP with orthogonal initialization (gain sqrt(2) inside, ``out_gain`` on the last layer)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        lin = nn.Linear(a, b)
        last = i == len(sizes) - 2
        nn.init.orthogonal_(lin.weight, gain=out_gain if last else math.sqrt(2), generator=generator)
        nn.init.zeros_(lin.bias)
        layers.append(lin)
        if not last:
            layers.append(nn.Tanh())
    return nn.Sequential(*layers)


class GaussianMLPPolicy(Controller):
    """Actor-critic for padded, design-conditioned observations.

    The observation is normalized by running statistics held in this module (so a saved controller
    is self-contained), padded entries are zeroed, and the design features are appended. Actor and
    critic are separate MLPs; the action standard deviation is a learned, state-independent vector.

    Args:
        obs_dim: Padded observation size.
        act_dim: Padded action size.
        feat_dim: Design-feature size (0 for a plain gymnasium env).
        hidden: Hidden layer sizes of actor and critic.
        log_std_init: Initial log standard deviation of the actions (in the [-1, 1] action scale).
        generator: Source of the initial weights (not a hyperparameter: not saved).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        feat_dim: int = 0,
        hidden: Sequence[int] = (128, 128, 128),
        log_std_init: float = 0.0,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__(
            obs_dim=int(obs_dim), act_dim=int(act_dim), feat_dim=int(feat_dim),
            hidden=[int(h) for h in hidden], log_std_init=float(log_std_init),
        )
        inp = int(obs_dim) + int(feat_dim)
        self.actor = mlp([inp, *hidden, act_dim], out_gain=0.01, generator=generator)
        self.critic = mlp([inp, *hidden, 1], out_gain=1.0, generator=generator)
        self.log_std = nn.Parameter(torch.full((int(act_dim),), float(log_std_init)))
        self.obs_rms = RunningMeanStd(int(obs_dim))

    def inputs(self, obs: torch.Tensor, feats: torch.Tensor, obs_mask: torch.Tensor | None = None) -> torch.Tensor:
        """Network input from raw padded observations and design features."""
        x = self.obs_rms.normalize(obs)
        if obs_mask is not None:
            x = x * obs_mask
        return torch.cat([x, feats], dim=-1) if feats.shape[-1] else x

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Action mean and value for network inputs ``x`` (see :meth:`inputs`)."""
        return self.actor(x), self.critic(x).squeeze(-1)

    def value(self, x: torch.Tensor) -> torch.Tensor:
        """State value for network inputs ``x``."""
        return self.critic(x).squeeze(-1)

    def log_prob(self, mean: torch.Tensor, actions: torch.Tensor, act_mask: torch.Tensor) -> torch.Tensor:
        """Gaussian log-density of ``actions``, summed over real action entries."""
        log_std = self.log_std.expand_as(mean)
        z = (actions - mean) / log_std.exp()
        per = -0.5 * z**2 - log_std - 0.5 * math.log(2 * math.pi)
        return (per * act_mask).sum(-1)

    def entropy(self, act_mask: torch.Tensor) -> torch.Tensor:
        """Entropy of the action distribution over real action entries, per sample."""
        per = self.log_std + 0.5 * (1.0 + math.log(2 * math.pi))
        return (per * act_mask).sum(-1)

    @torch.no_grad()
    def act(
        self,
        obs: torch.Tensor,
        feats: torch.Tensor,
        obs_mask: torch.Tensor | None = None,
        deterministic: bool = True,
        generator: torch.Generator | None = None,
    ) -> torch.Tensor:
        """Actions in [-1, 1] for raw observations (the mean when ``deterministic``).

        The inputs may live on any device: they are moved to the policy's, and the actions come back
        on the device of ``obs`` (a caller stepping a numpy batch passes and gets CPU tensors). The
        noise is drawn on the generator's device.
        """
        dev = self.log_std.device
        mask = None if obs_mask is None else obs_mask.to(dev)
        mean = self.actor(self.inputs(obs.to(dev), feats.to(dev), mask))
        if not deterministic:
            noise = torch.randn(mean.shape, generator=generator, device=generator_device(generator))
            mean = mean + self.log_std.exp() * noise.to(dev)
        return mean.clamp(-1.0, 1.0).to(obs.device)


def mlp_policy(obs_dim: int, act_dim: int, feat_dim: int, space: Any = None, task: Any = None,
               generator: torch.Generator | None = None, hidden: Sequence[int] = (128, 128, 128),
               log_std_init: float = 0.0) -> GaussianMLPPolicy:
    """The ``mlp`` controller: a :class:`GaussianMLPPolicy` for any space (a trainer supplies the sizes, the space,
    the task and the generator; see :class:`coopt_core.controller.PolicyFactory`).

    Args:
        obs_dim: Padded observation size.
        act_dim: Padded action size.
        feat_dim: Design-feature size.
        space: The design space (unused: the MLP reads design features).
        task: The task (unused).
        generator: Source of the initial weights.
        hidden: Hidden layer sizes of actor and critic (3 x 128 tanh in the thesis).
        log_std_init: Initial action log-std (actions live in [-1, 1]).

    Raises:
        ConfigError: For an empty or non-positive ``hidden``.
    """
    if not hidden or any(int(h) < 1 for h in hidden):
        raise ConfigError(f"controller.hidden must be a non-empty list of positive sizes; got {list(hidden)}.")
    return GaussianMLPPolicy(obs_dim, act_dim, feat_dim, hidden=[int(h) for h in hidden],
                             log_std_init=log_std_init, generator=generator)
