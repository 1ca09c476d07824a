"""Batched stepping of many different designs at once.

A :class:`DesignBatchEnv` steps ``n`` environments, one per design, whose observation and action
sizes may differ. Observations and actions are padded to the largest size; masks say which entries
are real. Environments reset automatically at the end of an episode; finished episodes' returns
and lengths are reported per design, with an ``unstable`` flag where the simulator diverged.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from coopt_core.design_space import Design


@dataclass
class EpisodeRecord:
    """One finished episode.

    Attributes:
        index: Which design of the batch (0..n-1).
        ret: Undiscounted return.
        length: Number of steps.
        unstable: Whether it ended because the simulation became unstable.
    """

    index: int
    ret: float
    length: int
    unstable: bool = False


@dataclass
class BatchStep:
    """The result of :meth:`DesignBatchEnv.step`; arrays have a leading batch dimension ``n``."""

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: np.ndarray
    """Observation that ended the episode where ``terminated | truncated`` (for bootstrapping), else ``obs``."""
    episodes: list[EpisodeRecord] = field(default_factory=list)


class DesignBatchEnv(abc.ABC):
    """Steps ``n`` designs at once with padded observations/actions and auto-reset.

    Attributes:
        designs: The designs, in batch order.
        features: Their design features, shape ``(n, feature_dim)``.
        obs_mask: ``(n, obs_dim)`` booleans, True where an observation entry is real.
        act_mask: ``(n, act_dim)`` booleans, True where an action entry is real.
    """

    designs: list[Design]
    features: np.ndarray
    obs_mask: np.ndarray
    act_mask: np.ndarray

    @property
    def num_envs(self) -> int:
        """Number of designs in the batch."""
        return len(self.designs)

    @property
    def obs_dim(self) -> int:
        """Padded observation size."""
        return int(self.obs_mask.shape[1])

    @property
    def act_dim(self) -> int:
        """Padded action size."""
        return int(self.act_mask.shape[1])

    @abc.abstractmethod
    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every environment; return padded observations ``(n, obs_dim)``."""

    @abc.abstractmethod
    def step(self, actions: np.ndarray) -> BatchStep:
        """Apply padded actions ``(n, act_dim)`` in [-1, 1] (padding ignored) and auto-reset finished envs."""

    def close(self) -> None:
        """Release worker processes or native resources."""


class SerialDesignBatchEnv(DesignBatchEnv):
    """Steps a list of ``gymnasium.Env`` in this process (the reference implementation).

    Actions arrive in [-1, 1] and are rescaled to each env's Box bounds. An env whose ``info``
    contains ``unstable=True`` (or whose observation is not finite) ends its episode flagged.

    Args:
        envs: One environment per design.
        designs: The designs.
        features: The designs' feature vectors.
        seed: Seed of the first reset.
    """

    def __init__(
        self,
        envs: Sequence[gym.Env],
        designs: Sequence[Design],
        features: Sequence[np.ndarray],
        seed: int | None = None,
    ) -> None:
        self.envs = list(envs)
        self.designs = list(designs)
        self.features = np.stack([np.asarray(f, dtype=np.float32) for f in features])
        obs_sizes = [int(np.prod(e.observation_space.shape or ())) for e in self.envs]
        act_sizes = [int(np.prod(e.action_space.shape or ())) for e in self.envs]
        self.obs_mask = np.arange(max(obs_sizes))[None, :] < np.array(obs_sizes)[:, None]
        self.act_mask = np.arange(max(act_sizes))[None, :] < np.array(act_sizes)[:, None]
        self._seed = seed
        self._returns = np.zeros(len(self.envs))
        self._lengths = np.zeros(len(self.envs), dtype=np.int64)
        self._obs = np.zeros(self.obs_mask.shape, dtype=np.float32)
        # per-env action rescaling from [-1, 1] to the Box bounds, precomputed: step() is the hot loop
        self._act_sizes = act_sizes
        self._act_low: list[np.ndarray | None] = []
        self._act_half_range: list[np.ndarray | None] = []
        for env in self.envs:
            space = env.action_space
            if isinstance(space, gym.spaces.Box):
                low = np.asarray(space.low, dtype=np.float64).reshape(-1)
                self._act_low.append(low)
                self._act_half_range.append(0.5 * (np.asarray(space.high, dtype=np.float64).reshape(-1) - low))
            else:
                self._act_low.append(None)
                self._act_half_range.append(None)

    def _put(self, i: int, obs: Any) -> None:
        flat = np.asarray(obs, dtype=np.float32).reshape(-1)
        self._obs[i, : flat.size] = flat

    def reset(self, seed: int | None = None) -> np.ndarray:
        seed = self._seed if seed is None else seed
        for i, env in enumerate(self.envs):
            obs, _ = env.reset(seed=None if seed is None else seed + i)
            self._put(i, obs)
        self._returns[:] = 0
        self._lengths[:] = 0
        return self._obs.copy()

    def step(self, actions: np.ndarray) -> BatchStep:
        actions = np.asarray(actions, dtype=np.float64)
        n = len(self.envs)
        reward = np.zeros(n, dtype=np.float32)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        final_obs = np.zeros_like(self._obs)
        episodes: list[EpisodeRecord] = []
        clipped = np.clip(actions, -1.0, 1.0)
        for i, env in enumerate(self.envs):
            a = clipped[i, : self._act_sizes[i]]
            low, half_range = self._act_low[i], self._act_half_range[i]
            if low is not None and half_range is not None:
                a = low + (a + 1.0) * half_range
            obs, r, term, trunc, info = env.step(a.reshape(env.action_space.shape))
            unstable = bool(info.get("unstable", False)) or not np.all(np.isfinite(obs))
            r = float(r)
            if not np.isfinite(r):
                r, unstable = 0.0, True
            reward[i] = r
            self._returns[i] += r
            self._lengths[i] += 1
            terminated[i] = bool(term) or unstable
            truncated[i] = bool(trunc) and not terminated[i]
            if terminated[i] or truncated[i]:
                flat = np.nan_to_num(np.asarray(obs, dtype=np.float32).reshape(-1))
                final_obs[i, : flat.size] = flat
                episodes.append(EpisodeRecord(i, float(self._returns[i]), int(self._lengths[i]), unstable))
                self._returns[i] = 0
                self._lengths[i] = 0
                obs, _ = env.reset()
            self._put(i, obs)
            if not (terminated[i] or truncated[i]):
                final_obs[i] = self._obs[i]
        return BatchStep(self._obs.copy(), reward, terminated, truncated, final_obs, episodes)

    def close(self) -> None:
        for env in self.envs:
            env.close()


def split(n: int, parts: int) -> list[slice]:
    """``parts`` contiguous slices covering ``range(n)`` as evenly as possible (no empty ones)."""
    parts = max(1, min(parts, n))
    bounds = np.linspace(0, n, parts + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


class _SerialShard:
    """A worker of :class:`ShardedDesignBatchEnv`: builds and steps its designs' envs serially."""

    def __init__(self, factory: Callable[[], SerialDesignBatchEnv], offset: int) -> None:
        self.batch = factory()
        self.offset = offset

    def masks(self) -> tuple[np.ndarray, np.ndarray]:
        return self.batch.obs_mask, self.batch.act_mask

    def reset(self, seed: int | None) -> np.ndarray:
        return self.batch.reset(None if seed is None else seed + self.offset)

    def step(self, actions: np.ndarray) -> BatchStep:
        return self.batch.step(actions)

    def close(self) -> None:
        self.batch.close()


@dataclass
class _ShardFactory:
    """Picklable factory of a :class:`_SerialShard` (called inside the worker)."""

    make_batch: Callable[..., SerialDesignBatchEnv]
    args: tuple
    offset: int

    def __call__(self) -> _SerialShard:
        return _SerialShard(lambda: self.make_batch(*self.args), self.offset)


class ShardedDesignBatchEnv(DesignBatchEnv):
    """A :class:`SerialDesignBatchEnv` cut into contiguous shards, each stepped by an executor's worker.

    Stepping and resets give the same numbers as one serial batch over all designs (each env keeps
    its global index for its reset seed), only the shards run at once, e.g. one process per core.

    Args:
        make_shard: ``make_shard(start, stop, *args)`` builds the serial batch of designs
            ``start:stop`` (inside the worker; picklable for process executors).
        args: Extra arguments of ``make_shard``.
        designs: All designs, in batch order.
        features: Their feature vectors.
        executor: Where the shards run (see :mod:`coopt_core.executor`).
        shards: Number of shards (at most one per design).
        seed: Seed of the first reset.
    """

    def __init__(self, make_shard: Callable[..., SerialDesignBatchEnv], args: tuple, designs: Sequence[Design],
                 features: Sequence[np.ndarray], executor: Any, shards: int, seed: int | None = None) -> None:
        self.designs = list(designs)
        self.features = np.stack([np.asarray(f, dtype=np.float32) for f in features])
        n = len(self.designs)
        self.slices = split(n, int(shards))
        self.executor = executor
        executor.start([_ShardFactory(make_shard, (s.start, s.stop, *args), s.start) for s in self.slices])
        masks = executor.call("masks", [()] * len(self.slices))
        width = max(m[0].shape[1] for m in masks), max(m[1].shape[1] for m in masks)
        self.obs_mask = np.zeros((n, width[0]), dtype=bool)
        self.act_mask = np.zeros((n, width[1]), dtype=bool)
        for s, (om, am) in zip(self.slices, masks):
            self.obs_mask[s, : om.shape[1]] = om
            self.act_mask[s, : am.shape[1]] = am
        self._seed = seed
        self._closed = False

    def _gather(self, parts: list[np.ndarray]) -> np.ndarray:
        out = np.zeros((self.num_envs, self.obs_dim), dtype=np.float32)
        for s, part in zip(self.slices, parts):
            out[s, : part.shape[1]] = part
        return out

    def reset(self, seed: int | None = None) -> np.ndarray:
        seed = self._seed if seed is None else seed
        return self._gather(self.executor.call("reset", [(seed,)] * len(self.slices)))

    def step(self, actions: np.ndarray) -> BatchStep:
        actions = np.asarray(actions, dtype=np.float64)
        steps = self.executor.call("step", [(actions[s],) for s in self.slices])
        episodes = [EpisodeRecord(s.start + e.index, e.ret, e.length, e.unstable)
                    for s, st in zip(self.slices, steps) for e in st.episodes]
        return BatchStep(
            self._gather([st.obs for st in steps]), np.concatenate([st.reward for st in steps]),
            np.concatenate([st.terminated for st in steps]), np.concatenate([st.truncated for st in steps]),
            self._gather([st.final_obs for st in steps]), episodes,
        )

    def close(self) -> None:
        if not self._closed:
            self.executor.close()
            self._closed = True
