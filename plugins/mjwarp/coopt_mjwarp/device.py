"""Warp devices, the kernel cache, and torch views of Warp arrays.

MuJoCo Warp compiles its kernels for each model structure on first use (about half a minute on a
CPU for the first robot, a few seconds for each further topology); Warp keeps the compiled modules
in its kernel cache on disk, so a later process loads them in milliseconds. The cache directory is
Warp's default (``~/.cache/warp/<warp version>``) unless ``COOPT_WARP_CACHE`` names another, so that
every process of a machine, and a CI job that keeps the directory, compiles each kernel once.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from coopt_core.batch import restore_array
from coopt_core.errors import ConfigError

if TYPE_CHECKING:
    import numpy as np
    import torch

DEVICES = ("cpu", "cuda")
"""Values of ``sim.device``."""

_READY: dict[str, bool] = {}


def init_warp() -> None:
    """Initialise Warp once per process: quiet, with a stable kernel cache directory."""
    if _READY.get("init"):
        return
    import warp as wp  # here, not at import: listing plugins does not load Warp

    wp.config.quiet = True
    wp.config.log_level = max(wp.config.log_level, wp.LOG_WARNING)  # no line per loaded kernel module
    cache = os.environ.get("COOPT_WARP_CACHE")
    if cache:
        wp.config.kernel_cache_dir = cache
    wp.init()
    _READY["init"] = True


def check_device(name: str) -> str:
    """``name`` if it is a valid ``sim.device`` (``"auto"`` resolved), without starting Warp for ``cpu``.

    Raises:
        ConfigError: For an unknown name, or CUDA on a machine without a CUDA device.
    """
    if name == "auto":
        import warp as wp

        init_warp()
        return "cuda" if wp.is_cuda_available() else "cpu"
    if name.split(":")[0] != "cpu":
        warp_device(name)
    return name


def warp_device(name: str) -> Any:
    """The Warp device of ``sim.device`` (``"cpu"`` or ``"cuda"``, or ``"cuda:1"``).

    Raises:
        ConfigError: For another name, or ``cuda`` on a machine without a CUDA device.
    """
    base = str(name).split(":")[0]
    if base not in DEVICES or (":" in str(name) and not str(name).split(":")[1].isdigit()):
        from coopt_core.errors import did_you_mean

        raise ConfigError(f"mjwarp: unknown device '{name}' (sim.device).{did_you_mean(str(name), DEVICES)} "
                          "Valid devices: 'cpu', 'cuda' (or 'cuda:N'), 'auto'.")
    import warp as wp

    init_warp()
    if base == "cuda" and not wp.is_cuda_available():
        raise ConfigError(f"mjwarp: sim.device={name} but Warp finds no CUDA device on this machine; use "
                          "sim.device=cpu, or +sim=mujoco for MuJoCo's CPU engine.")
    return wp.get_device(str(name))


def torch_device(device: Any) -> torch.device:
    """The torch device of a Warp device (``wp.to_torch`` views live there)."""
    import torch
    import warp as wp

    return torch.device(wp.device_to_torch(device))


def view(array: Any) -> torch.Tensor:
    """A torch view of a Warp array (no copy); vector dtypes add a trailing dimension."""
    import warp as wp

    return wp.to_torch(array, requires_grad=False)


def tensor_snapshot(tensor: torch.Tensor) -> np.ndarray:
    """A host copy of ``tensor`` for a snapshot."""
    return tensor.detach().cpu().numpy().copy()


def restore_tensor(target: torch.Tensor, value: Any, what: str) -> None:
    """Copy a snapshot's array into ``target`` in place (on its device), checking its shape.

    Raises:
        ConfigError: Naming ``what`` and both shapes, where they differ.
    """
    import torch

    buffer = tensor_snapshot(target)
    restore_array(buffer, value, what)
    target.copy_(torch.from_numpy(buffer).to(target.device))
