"""Assertions and probes shared by the contracts, for plugin tests of their own."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import torch

from coopt_core.simulator import Simulator


def assert_same_state(a: Any, b: Any, where: str = "state") -> None:
    """Assert that two states are identical, bit for bit.

    States are what ``state_dict`` methods return and checkpoints hold: nested dicts, lists and
    tuples of tensors, arrays, numbers, strings and None. NaN equals NaN; a list equals a tuple with
    the same items (JSON turns tuples into lists).

    Args:
        a: One state.
        b: The other.
        where: The name of the state, for the message.

    Raises:
        AssertionError: Naming the first entry (as a path of keys) where the states differ.
    """
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        if set(a) != set(b):
            raise AssertionError(f"{where}: keys differ: only in one {sorted(map(str, set(a) - set(b)))}, "
                                 f"only in the other {sorted(map(str, set(b) - set(a)))}")
        for key in a:
            assert_same_state(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            raise AssertionError(f"{where}: lengths differ: {len(a)} != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_state(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor) or isinstance(b, torch.Tensor):
        if not (isinstance(a, torch.Tensor) and isinstance(b, torch.Tensor)):
            raise AssertionError(f"{where}: a tensor and a {type(b if isinstance(a, torch.Tensor) else a).__name__}")
        if a.dtype != b.dtype or a.shape != b.shape:
            raise AssertionError(f"{where}: {a.dtype}{tuple(a.shape)} != {b.dtype}{tuple(b.shape)}")
        if not torch.equal(a, b) and not _equal_with_nan(a.detach().cpu().numpy(), b.detach().cpu().numpy()):
            raise AssertionError(f"{where}: tensors differ (max abs difference "
                                 f"{float((a.double() - b.double()).abs().nan_to_num(0.0).max())})")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape or not _equal_with_nan(x, y):
            raise AssertionError(f"{where}: arrays differ: {x!r} != {y!r}")
    elif _is_number(a) and _is_number(b):
        fa, fb = float(a), float(b)
        if not (fa == fb or (math.isnan(fa) and math.isnan(fb))):
            raise AssertionError(f"{where}: {a!r} != {b!r}")
    elif a != b:
        raise AssertionError(f"{where}: {a!r} != {b!r}")


def same_state(a: Any, b: Any) -> bool:
    """Whether two states are identical, bit for bit (see :func:`assert_same_state`)."""
    try:
        assert_same_state(a, b)
    except AssertionError:
        return False
    return True


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def _equal_with_nan(x: np.ndarray, y: np.ndarray) -> bool:
    if x.dtype.kind in "fc" or y.dtype.kind in "fc":
        return bool(np.array_equal(x, y, equal_nan=True))
    return bool(np.array_equal(x, y))


TIMING_KEYS = ("wall_time", "wall_time_s", "cpu_time_s", "versions")
"""Keys of ``metrics.jsonl`` records and ``summary.json`` that differ between identical runs."""


def run_records(run_dir: str | Path, ignore: Iterable[str] = ()) -> list[dict[str, Any]]:
    """The records of a run's ``metrics.jsonl``, without the timing keys and those in ``ignore``.

    Args:
        run_dir: The run directory.
        ignore: Further keys to drop, e.g. a trainer's throughput metrics.
    """
    drop = {*TIMING_KEYS, *ignore}
    lines = (Path(run_dir) / "metrics.jsonl").read_text().splitlines()
    return [{k: v for k, v in json.loads(line).items() if k not in drop} for line in lines if line.strip()]


def run_summary(run_dir: str | Path, ignore: Iterable[str] = ()) -> dict[str, Any]:
    """A run's ``summary.json`` without the timing keys and those in ``ignore``."""
    drop = {*TIMING_KEYS, *ignore}
    data = json.loads((Path(run_dir) / "summary.json").read_text())
    return {k: v for k, v in data.items() if k not in drop}


class EpisodeCounter:
    """Counts the episodes that a simulator's environments run, while active (a context manager).

    Every env that :meth:`~coopt_core.simulator.EpisodicSimulator.make_env` builds counts the steps
    that end an episode; every batch that :meth:`~coopt_core.simulator.EpisodicSimulator.make_batch`
    builds counts its designs that finished an episode (a batch evaluation takes the first
    episode of each design). The simulator's methods are wrapped on the instance only and restored
    on exit; the envs and batches keep their types.

    Args:
        simulator: The simulator to watch (an episodic one).

    Attributes:
        episodes: Episodes counted so far.
    """

    def __init__(self, simulator: Simulator) -> None:
        self.simulator = simulator
        self.episodes = 0
        self._active = False
        self._saved: dict[str, Any] = {}

    def __enter__(self) -> EpisodeCounter:
        sim = self.simulator
        for name, watch in (("make_env", self._watch_env), ("make_batch", self._watch_batch)):
            if not hasattr(sim, name):
                continue
            if name in vars(sim):
                self._saved[name] = vars(sim)[name]
            setattr(sim, name, self._wrap(getattr(sim, name), watch))
        self._active = True
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._active = False
        for name in ("make_env", "make_batch"):
            if name in self._saved:
                setattr(self.simulator, name, self._saved.pop(name))
            elif name in vars(self.simulator):
                delattr(self.simulator, name)

    @staticmethod
    def _wrap(make: Any, watch: Any) -> Any:
        def wrapped(*args: Any, **kwargs: Any) -> Any:
            obj = make(*args, **kwargs)
            watch(obj)
            return obj

        return wrapped

    def _watch_env(self, env: Any) -> None:
        step = env.step

        def counting_step(action: Any) -> Any:
            out = step(action)
            if self._active and (bool(out[2]) or bool(out[3])):
                self.episodes += 1
            return out

        env.step = counting_step

    def _watch_batch(self, batch: Any) -> None:
        step = batch.step
        finished: set[int] = set()

        def counting_step(actions: Any) -> Any:
            out = step(actions)
            if self._active:
                new = {int(e.index) for e in out.episodes} - finished
                finished.update(new)
                self.episodes += len(new)
            return out

        batch.step = counting_step

