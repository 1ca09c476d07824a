"""Controllers: design-conditioned policies and inference networks (torch modules)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from coopt_core.checkpoint import load_tensors, save_tensors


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
