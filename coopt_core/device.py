"""Devices: where a run's tensors live (``device=auto|cpu|cuda|cuda:N``).

The run-level ``device`` (``conf/config.yaml``) is resolved once, by the runner, into
:attr:`~coopt_core.run_context.RunContext.device`. A component that owns tensors declares a
``device`` parameter whose default None means "the run's device": :meth:`RunContext.make
<coopt_core.run_context.RunContext.make>` passes the run's device to it, and a value in its config
(``trainer.device=cpu``) overrides it for that component alone.

Randomness stays where it was: the run's generators are CPU generators, and a component on a CUDA
device draws from them on the CPU and moves the draws (:func:`generator_device`), so a seed gives the
same random numbers on every device and CPU results do not change with the setting.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import torch

from coopt_core.errors import ConfigError, did_you_mean

DEVICE_OPTIONS = ("auto", "cpu", "cuda", "cuda:N")
"""What a ``device`` setting may say (``cuda:N``: the CUDA device of index N)."""

_CUDA = re.compile(r"cuda(:\d+)?")
_ALIASES = {"gpu": "cuda", "nvidia": "cuda", "host": "cpu"}


def resolve_device(value: str | torch.device | None) -> torch.device:
    """The torch device a ``device`` setting names.

    Args:
        value: ``"auto"`` (CUDA where torch sees a CUDA device, else the CPU), ``"cpu"``, ``"cuda"``,
            ``"cuda:N"``, a :class:`torch.device`, or None (the CPU: a component built outside a run,
            where no run device is passed to it).

    Raises:
        ConfigError: For a name that is not a device, or a CUDA device that torch cannot see (naming
            why: a CPU build of torch, no visible GPU, or an index beyond the visible devices).
    """
    if value is None:
        return torch.device("cpu")
    text = str(value).strip().lower() if isinstance(value, str) else str(value)
    if text == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if text == "cpu":
        return torch.device("cpu")
    if _CUDA.fullmatch(text):
        _check_cuda(text)
        return torch.device(text)
    hint = f" Did you mean '{_ALIASES[text]}'?" if text in _ALIASES else did_you_mean(text, ("auto", "cpu", "cuda"))
    raise ConfigError(
        f"The device {str(value)!r} is not a device coopt knows.{hint} "
        f"Valid options: {', '.join(DEVICE_OPTIONS)} (auto = CUDA where torch sees a CUDA device, else the CPU)."
    )


def _check_cuda(name: str) -> None:
    if not torch.cuda.is_available():
        if torch.version.cuda is None:
            why = f"this torch ({torch.__version__}) is a CPU build (torch.version.cuda is None)"
        else:
            why = (f"torch {torch.__version__} is built for CUDA {torch.version.cuda}, but torch.cuda.is_available() "
                   "is False: no GPU or driver is visible (check nvidia-smi and CUDA_VISIBLE_DEVICES)")
        raise ConfigError(
            f"The device '{name}' asks for CUDA, but no CUDA device is visible: {why}. "
            f"Use device=cpu, or device=auto (CUDA where available, else the CPU); valid options: "
            f"{', '.join(DEVICE_OPTIONS)}."
        )
    index = int(name.split(":")[1]) if ":" in name else 0
    count = torch.cuda.device_count()
    if index >= count:
        raise ConfigError(
            f"The device '{name}' names CUDA device {index}, but torch sees {count} "
            f"(cuda:0 to cuda:{count - 1}). Use one of those, device=cuda (the first) or device=auto."
        )


def generator_device(generator: torch.Generator | None) -> torch.device:
    """The device to draw random numbers on from ``generator``: its own (the CPU for None, torch's default).

    Draw there and move the result (``torch.randn(shape, generator=g, device=generator_device(g)).to(device)``):
    a CPU generator then gives the same numbers whatever device the result lives on.
    """
    return torch.device("cpu") if generator is None else generator.device


def to_device(x: Any, device: torch.device, dtype: torch.dtype | None = None) -> torch.Tensor:
    """``x`` as a tensor on ``device``: a tensor already there (with that dtype) is returned as it is; a
    numpy array or a tensor elsewhere is copied once."""
    if isinstance(x, torch.Tensor):
        return x.to(device=device, dtype=dtype)
    return torch.as_tensor(np.asarray(x), dtype=dtype, device=device)


def to_numpy(x: torch.Tensor | np.ndarray) -> np.ndarray:
    """``x`` as a numpy array on the host (a device tensor is copied back; a CPU tensor shares its memory)."""
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().numpy()
    return np.asarray(x)


__all__ = ["DEVICE_OPTIONS", "generator_device", "resolve_device", "to_device", "to_numpy"]
