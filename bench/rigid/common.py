"""Shared helpers of the rigid-body benchmarks."""

from __future__ import annotations

import os
import platform
import time

import numpy as np


def cpu_model() -> str:
    """The CPU's model name, family and model (from ``/proc/cpuinfo`` on Linux), else the platform's processor."""
    info: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                if not key.strip():
                    break  # the first processor's block is enough
                info.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    if "model name" not in info:
        return platform.processor() or platform.machine()
    return f"{info['model name']} (family {info.get('cpu family', '?')}, model {info.get('model', '?')})"


def machine() -> str:
    """CPU count and model, load average, Python version and date, for the record."""
    load = os.getloadavg()
    return (f"{len(os.sched_getaffinity(0))} cores, load average {load[0]:.2f}/{load[1]:.2f}/{load[2]:.2f}, "
            f"{cpu_model()}, Python {platform.python_version()}, {time.strftime('%Y-%m-%d')}")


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
