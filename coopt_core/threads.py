"""Thread counts that follow the cores actually free (torch and BLAS oversubscription is costly)."""

from __future__ import annotations

import os


def available_cores() -> int:
    """Cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1


def free_cores() -> int:
    """Cores not busy with other work, from the 1-minute load average (at least 1).

    The load average counts this process too (it is running while it asks), so one core's worth of
    load is taken to be our own.
    """
    cores = available_cores()
    try:
        busy = max(0.0, os.getloadavg()[0] - 1.0)
    except OSError:  # pragma: no cover
        busy = 0.0
    return max(1, min(cores, int(cores - busy + 0.5)))


def configure_threads(threads: int | None = None) -> int:
    """Set torch's and BLAS's thread counts to ``threads`` (default: the free cores); return it."""
    import torch

    n = int(threads) if threads else free_cores()
    torch.set_num_threads(n)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(n)
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        pass
    return n
