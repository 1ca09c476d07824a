"""Shared helpers of the rigid-body benchmarks."""

from __future__ import annotations

import os
import platform
import time

import numpy as np


def machine() -> str:
    """CPU count, load average and Python version, for the record."""
    load = os.getloadavg()
    return (f"{len(os.sched_getaffinity(0))} cores, load average {load[0]:.2f}/{load[1]:.2f}/{load[2]:.2f}, "
            f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")


def ant_designs(n: int, seed: int = 0) -> tuple[object, list[np.ndarray]]:
    """The ``ant`` space and ``n`` distinct designs sampled uniformly."""
    from coopt_roboschool.spaces import AntSpace

    space = AntSpace()
    space.name = "ant"
    return space, space.sample(n, np.random.default_rng(seed))


def timed(fn, repeats: int = 1) -> float:
    """Best wall time of ``repeats`` calls."""
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best
