"""Controllers: design-conditioned policies and inference networks (torch modules).

A ``controller`` component that a trainer of episodic simulators builds (e.g. ``ppo``'s policy) is
registered as a :class:`PolicyFactory`: the trainer passes the batch's sizes, the space, the task
and the run's generator, and the config passes the controller's own hyperparameters.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import torch

from coopt_core.checkpoint import load_tensors, save_tensors

if TYPE_CHECKING:
    from coopt_core.design_space import DesignSpace
    from coopt_core.task import Task


class Controller(torch.nn.Module):
    """A torch module that controls (or infers for) designs.

    Subclasses call ``super().__init__(**hparams)`` with the JSON-compatible arguments that rebuild
    them; :meth:`save` stores those plus the weights, :meth:`load` rebuilds without unpickling code.

    Args:
        **hparams: Constructor arguments, kept in :attr:`hparams`.
    """

    name: str = ""

    def __init__(self, **hparams: Any) -> None:
        super().__init__()
        self.hparams = dict(hparams)

    def save(self, path: str | Path) -> None:
        """Write hyperparameters and weights to ``path`` (a ``.pt`` file loadable with ``weights_only``)."""
        save_tensors(path, {"hparams": self.hparams, "state": self.state_dict()})

    @classmethod
    def load(cls, path: str | Path, **overrides: Any) -> Controller:
        """Rebuild a controller saved with :meth:`save`.

        Args:
            path: The file written by :meth:`save`.
            **overrides: Constructor arguments that replace the saved ones.
        """
        data = load_tensors(path)
        ctrl = cls(**{**data["hparams"], **overrides})
        ctrl.load_state_dict(data["state"])
        return ctrl


class PolicyFactory(Protocol):
    """How a trainer builds its policy from the ``controller`` group (``ctx.make("controller", ...)``).

    The factory's other keyword arguments are the controller's config parameters.
    """

    def __call__(self, *, obs_dim: int, act_dim: int, feat_dim: int, space: DesignSpace, task: Task,
                 generator: torch.Generator | None, **params: Any) -> Controller:
        """Build the policy.

        Args:
            obs_dim: Padded observation size of the batches it will see.
            act_dim: Padded action size.
            feat_dim: Design-feature size (``space.feature_dim``).
            space: The design space (e.g. to read a grammar's bounds).
            task: The task (e.g. to read how many terrain samples it observes).
            generator: The source of the initial weights (the run's torch generator).
            **params: The controller's config parameters.
        """
        ...
