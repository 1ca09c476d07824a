"""Thread counts that follow the cores actually free (torch and BLAS oversubscription is costly)."""

from __future__ import annotations

import os
import time


def available_cores() -> int:
    """Cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1


def busy_cores(interval: float = 0.1) -> float | None:
    """Cores kept busy by other processes right now, from ``/proc/stat`` over ``interval`` seconds.

    This process sleeps while it measures, so it does not count itself. None where ``/proc/stat``
    cannot be read.
    """

    def sample() -> list[int]:
        with open("/proc/stat") as fh:
            return [int(v) for v in fh.readline().split()[1:]]

    try:
        before = sample()
        time.sleep(interval)
        after = sample()
    except (OSError, ValueError):
        return None
    delta = [b - a for a, b in zip(before, after)]
    total = sum(delta)
    if total <= 0:
        return None
    idle = delta[3] + (delta[4] if len(delta) > 4 else 0)  # idle + iowait
    return (os.cpu_count() or 1) * (1.0 - idle / total)


_LAST: tuple[float, int] | None = None


def free_cores(max_age: float = 5.0) -> int:
    """Cores not busy with other work (at least 1).

    Measured from ``/proc/stat`` over a tenth of a second (the load average lags by a minute);
    elsewhere from the 1-minute load average, less one core's worth taken to be this process.
    A measurement younger than ``max_age`` seconds is reused: simulators ask every time they
    build a batch, and the measurement sleeps.
    """
    global _LAST
    now = time.monotonic()
    if _LAST is not None and now - _LAST[0] < max_age:
        return _LAST[1]
    cores = available_cores()
    busy = busy_cores()
    if busy is None:
        try:
            busy = max(0.0, os.getloadavg()[0] - 1.0)
        except OSError:  # pragma: no cover
            busy = 0.0
    free = max(1, min(cores, int(cores - busy + 0.5)))
    _LAST = (time.monotonic(), free)
    return free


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
