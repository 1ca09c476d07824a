"""Batched stepping of many different designs at once.

A :class:`DesignBatchEnv` steps ``n`` environments, one per design, whose observation and action
sizes may differ. Observations and actions are padded to the largest size; masks say which entries
are real. Environments reset automatically at the end of an episode; finished episodes' returns
and lengths are reported per design, with an ``unstable`` flag where the simulator diverged.

There is one implementation, :class:`ShardedDesignBatchEnv`: the designs are cut into contiguous
shards, each stepped by a :class:`BatchWorker` that an executor hosts (in this process, in local
processes, or remotely; see :mod:`coopt_core.executor`). A simulator supplies the worker of its
engine; the bookkeeping every worker shares (auto-reset, returns, lengths, unstable episodes) is
written once, in :class:`BatchWorker`. :class:`EnvWorker` steps a list of ``gymnasium.Env`` and is
what a simulator gets by default.

Snapshots (optional). A batch whose workers can hand over their state gives a snapshot
(:meth:`DesignBatchEnv.snapshot`): everything needed to continue its episodes bit for bit in a
fresh batch of the same designs (:meth:`DesignBatchEnv.restore`), such as a checkpoint holds. It is
kept per design, so it restores into a batch cut into other shards. A worker declares the
capability by overriding :meth:`BatchWorker._snapshot` and :meth:`BatchWorker._restore` (the
default: None, it cannot snapshot; the batch's snapshot is then None); :class:`EnvWorker` snapshots
envs that are :class:`SnapshotEnv`.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch

from coopt_core.design_space import Design
from coopt_core.device import to_device, to_numpy
from coopt_core.errors import ConfigError

if TYPE_CHECKING:
    from coopt_core.executor import Executor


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
    """The result of :meth:`DesignBatchEnv.step`; arrays have a leading batch dimension ``n``.

    They are numpy arrays, or torch tensors on the batch's :attr:`DesignBatchEnv.device` where it declares one.
    """

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: np.ndarray
    """Observation that ended the episode where ``terminated | truncated`` (for bootstrapping), else ``obs``."""
    episodes: list[EpisodeRecord] = field(default_factory=list)


SNAPSHOT_FORMAT = 1
"""Version of :meth:`DesignBatchEnv.snapshot`'s layout."""


def _checkpoint_safe(obj: Any) -> Any:
    """``obj`` with numpy arrays as tensors and numpy scalars as Python numbers (what checkpoints hold)."""
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(obj.copy())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: _checkpoint_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_checkpoint_safe(v) for v in obj]
    return obj


def _arrays(obj: Any) -> Any:
    """Inverse of :func:`_checkpoint_safe`: tensors back to numpy arrays (lists stay lists)."""
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu().numpy().copy()
    if isinstance(obj, dict):
        return {k: _arrays(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_arrays(v) for v in obj]
    return obj


def _described(obj: Any) -> str:
    """A short description of a snapshot's content for an error message."""
    if isinstance(obj, dict):
        return f"with the keys {sorted(map(str, obj))}"
    if isinstance(obj, (list, tuple)):
        return f"of {len(obj)} entries"
    return repr(obj)[:60]


def snapshot_part(snapshot: Any, key: str, kind: type | tuple[type, ...], what: str) -> Any:
    """``snapshot[key]`` checked to be of ``kind``, for the ``_restore`` of workers and shards.

    Raises:
        ConfigError: Naming ``what`` the snapshot belongs to, where the key is missing or of another type.
    """
    if not isinstance(snapshot, dict) or key not in snapshot:
        raise ConfigError(f"The snapshot of {what} lacks '{key}' (it is a {type(snapshot).__name__} "
                          f"{_described(snapshot)}).")
    value = snapshot[key]
    if not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise ConfigError(f"The snapshot of {what} holds a {type(value).__name__} as '{key}'; it must be {names}.")
    return value


def restore_array(target: np.ndarray, value: Any, what: str) -> None:
    """Copy a snapshot's array into ``target`` in place, checking its shape.

    Raises:
        ConfigError: Naming ``what`` and both shapes, where they differ.
    """
    arr = np.asarray(value)
    if arr.shape != target.shape:
        raise ConfigError(f"The snapshot of {what} holds an array of shape {arr.shape}; this batch's is "
                          f"{target.shape} (a snapshot of other designs or another simulator).")
    np.copyto(target, arr, casting="unsafe")


class DesignBatchEnv(abc.ABC):
    """Steps ``n`` designs at once with padded observations/actions and auto-reset.

    Public methods validate, then call the ``_methods`` that implementations provide.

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

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every environment; return padded observations ``(n, obs_dim)``.

        Args:
            seed: Seed of the resets (design ``i`` draws from a seed derived from it and ``i``);
                None: the batch's own seed.
        """
        return self._reset(None if seed is None else int(seed))

    @property
    def device(self) -> torch.device | None:
        """Where a batch that simulates on a torch device keeps its results; None (the default): numpy.

        A batch that declares a device returns torch tensors on it from :meth:`reset` and in every
        :class:`BatchStep` (``obs``, ``reward``, ``terminated``, ``truncated``, ``final_obs``; the
        episodes stay a list of :class:`EpisodeRecord`), and takes actions as tensors without a copy
        through the host. Every other batch returns numpy arrays.
        """
        return None

    def step(self, actions: np.ndarray | torch.Tensor) -> BatchStep:
        """Apply padded actions ``(n, act_dim)`` in [-1, 1] (padding ignored) and auto-reset finished envs.

        Actions may be a numpy array or a torch tensor. A batch with a :attr:`device` takes them as a
        float64 tensor on it (a tensor already there is not copied through the host) and returns
        tensors there; any other batch takes them as a float64 numpy array and returns numpy arrays.

        Raises:
            ValueError: For actions of another shape (a programming error, not a user's).
        """
        device = self.device
        if device is not None:
            actions = to_device(actions, device, torch.float64)
        else:
            actions = np.asarray(to_numpy(actions) if isinstance(actions, torch.Tensor) else actions,
                                 dtype=np.float64)
        if tuple(actions.shape) != (self.num_envs, self.act_dim):
            raise ValueError(f"Batch actions must have shape {(self.num_envs, self.act_dim)}; "
                             f"got {tuple(actions.shape)}.")
        return self._step(actions)

    def render(self, index: int, width: int = 320, height: int = 240) -> np.ndarray | None:
        """An RGB frame ``(height, width, 3)`` of design ``index``; None where the simulator cannot render.

        Raises:
            IndexError: For an index outside the batch.
        """
        if not 0 <= int(index) < self.num_envs:
            raise IndexError(f"design {index} of a batch of {self.num_envs}")
        return self._render(int(index), int(width), int(height))

    def snapshot(self) -> dict[str, Any] | None:
        """The state of every design's episode, for :meth:`restore` into a fresh batch of the same designs.

        Taken after a step (or reset), it holds what the next steps depend on (engine states,
        step counts, returns so far, the random state of later resets), as tensors, numbers,
        strings, lists and dicts only, so a checkpoint can hold it. None where the batch cannot
        snapshot (its simulator's workers do not offer it); then a fresh batch starts new episodes.
        """
        state = self._snapshot()
        return None if state is None else _checkpoint_safe(state)

    def restore(self, snapshot: dict[str, Any]) -> None:
        """Continue the episodes of :meth:`snapshot` (of a batch of the same designs, however cut into shards).

        The next :meth:`step` then gives what the snapshotted batch's next step gave, bit for bit.
        The caller keeps the last observations itself (as it kept those of the snapshotted batch).

        Raises:
            ConfigError: For a snapshot of another batch (other designs, another simulator) or a
                damaged one, naming what does not fit.
        """
        if not isinstance(snapshot, dict) or snapshot.get("format") != SNAPSHOT_FORMAT:
            raise ConfigError(f"A batch snapshot is a dict of format {SNAPSHOT_FORMAT}; got "
                              f"{type(snapshot).__name__} {_described(snapshot)}.")
        self._restore(_arrays(snapshot))

    def close(self) -> None:
        """Release worker processes or native resources."""

    def _snapshot(self) -> dict[str, Any] | None:
        """The batch's snapshot (numpy arrays allowed), or None: it cannot snapshot (the default)."""
        return None

    def _restore(self, snapshot: dict[str, Any]) -> None:
        """Restore a snapshot of :meth:`_snapshot` (only called where it gave one)."""
        raise ConfigError(f"A {type(self).__name__} cannot restore a snapshot: it takes none.")

    @abc.abstractmethod
    def _reset(self, seed: int | None) -> np.ndarray: ...

    @abc.abstractmethod
    def _step(self, actions: Any) -> BatchStep:
        """Step with validated actions: a float64 array, or a tensor on :attr:`device` where it is set."""

    def _render(self, index: int, width: int, height: int) -> np.ndarray | None:
        return None


@dataclass
class ShardStep:
    """What an engine's shard reports after one step of its ``k`` designs, before auto-reset.

    Attributes:
        obs: ``(k, width)`` observations (float32, padded to the shard's largest design).
        reward: ``(k,)`` rewards (float64).
        terminated: ``(k,)`` episodes that ended in a terminal state.
        truncated: ``(k,)`` episodes cut by a time limit.
        unstable: ``(k,)`` designs whose simulation diverged (their episodes end, flagged).
    """

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    unstable: np.ndarray


class BatchWorker(abc.ABC):
    """One shard of a batch: ``k`` designs stepped in one process, hosted by an executor.

    The public methods are what :class:`ShardedDesignBatchEnv` calls through the executor. They keep
    each design's running return and length, end episodes whose simulation diverged (a non-finite
    observation or reward, or the engine's flag), reset finished designs and report their episodes.
    An engine implements the ``_methods``; indices are local to the shard (``0..k-1``).
    """

    _returns: np.ndarray | None = None
    _lengths: np.ndarray | None = None

    def sizes(self) -> tuple[np.ndarray, np.ndarray]:
        """Observation and action sizes ``(k,)`` of each design of the shard."""
        obs_sizes, act_sizes = self._sizes()
        obs, act = np.asarray(obs_sizes, dtype=np.int64), np.asarray(act_sizes, dtype=np.int64)
        self._returns = np.zeros(len(obs))
        self._lengths = np.zeros(len(obs), dtype=np.int64)
        return obs, act

    def reset(self, seed: int | None) -> np.ndarray:
        """Reset every design of the shard (``seed``: the batch's seed, or None); return ``(k, width)``."""
        self.sizes()  # fresh counters
        return np.asarray(self._reset(seed), dtype=np.float32)

    def step(self, actions: np.ndarray) -> BatchStep:
        """One control step of every design, ``actions`` ``(k, >= largest action size)`` in [-1, 1]."""
        if self._returns is None or self._lengths is None:
            raise RuntimeError("reset a batch worker before stepping it")
        out = self._step(actions)
        obs = np.asarray(out.obs, dtype=np.float32)
        reward = np.asarray(out.reward, dtype=np.float64)
        finite_reward = np.isfinite(reward)
        unstable = np.asarray(out.unstable, dtype=bool) | ~finite_reward | ~np.isfinite(obs).all(axis=1)
        reward = np.where(finite_reward, reward, 0.0)
        terminated = np.asarray(out.terminated, dtype=bool) | unstable
        truncated = np.asarray(out.truncated, dtype=bool) & ~terminated
        self._returns += reward
        self._lengths += 1
        done = terminated | truncated
        final = obs
        episodes: list[EpisodeRecord] = []
        if done.any():
            idx = np.flatnonzero(done)
            final = obs.copy()
            final[idx] = np.nan_to_num(obs[idx])
            episodes = [EpisodeRecord(int(i), float(self._returns[i]), int(self._lengths[i]), bool(unstable[i]))
                        for i in idx]
            self._returns[idx] = 0
            self._lengths[idx] = 0
            obs = obs.copy()
            obs[idx] = self._reset_some(idx)
        return BatchStep(obs, reward.astype(np.float32), terminated, truncated, final, episodes)

    def render(self, index: int, width: int, height: int) -> np.ndarray | None:
        """A frame of design ``index`` of the shard; None where the engine cannot render."""
        return self._render(index, width, height)

    def snapshot(self) -> list[dict[str, Any]] | None:
        """One snapshot per design of the shard (see :meth:`DesignBatchEnv.snapshot`); None where the
        engine cannot snapshot."""
        if self._returns is None or self._lengths is None:
            raise RuntimeError("reset a batch worker before taking its snapshot")
        engine = self._snapshot()
        if engine is None:
            return None
        if len(engine) != len(self._returns):
            raise RuntimeError(f"{type(self).__name__}._snapshot gave {len(engine)} snapshots for "
                               f"{len(self._returns)} designs")
        return [{"worker": type(self).__name__, "return": float(self._returns[i]), "length": int(self._lengths[i]),
                 "engine": e} for i, e in enumerate(engine)]

    def restore(self, snapshots: list[dict[str, Any]]) -> None:
        """Continue the episodes of :meth:`snapshot`'s per-design snapshots (of the shard's designs).

        Raises:
            ConfigError: For snapshots of another worker or another number of designs.
        """
        obs_sizes, _ = self.sizes()  # fresh counters
        what = f"a shard of {len(obs_sizes)} designs ({type(self).__name__})"
        if not isinstance(snapshots, list) or len(snapshots) != len(obs_sizes):
            raise ConfigError(f"The snapshot of {what} holds {_described(snapshots)} instead of one per design.")
        for i, snap in enumerate(snapshots):
            worker = snapshot_part(snap, "worker", str, what)
            if worker != type(self).__name__:
                raise ConfigError(f"The snapshot of {what} was taken from a {worker}: another simulator's batch.")
            assert self._returns is not None and self._lengths is not None
            self._returns[i] = float(snapshot_part(snap, "return", (int, float), what))
            self._lengths[i] = int(snapshot_part(snap, "length", int, what))
        self._restore([snap.get("engine") for snap in snapshots])

    def close(self) -> None:
        """Release the engine."""

    def _snapshot(self) -> list[Any] | None:
        """The engine's snapshot of each design (numbers, strings, numpy arrays, lists and dicts), or
        None: the engine cannot snapshot (the default). Called after a step or reset."""
        return None

    def _restore(self, snapshots: list[Any]) -> None:
        """Put every design back into the state of its :meth:`_snapshot` (raise ConfigError where one does not fit)."""
        raise ConfigError(f"{type(self).__name__} cannot restore a snapshot: it takes none.")

    @abc.abstractmethod
    def _sizes(self) -> tuple[Sequence[int], Sequence[int]]:
        """Observation and action sizes of each design."""

    @abc.abstractmethod
    def _reset(self, seed: int | None) -> np.ndarray:
        """Reset every design (reseeded from ``seed`` when given); return ``(k, width)`` observations."""

    @abc.abstractmethod
    def _reset_some(self, indices: np.ndarray) -> np.ndarray:
        """Reset the designs at ``indices`` (no reseeding); return their observations ``(len(indices), width)``."""

    @abc.abstractmethod
    def _step(self, actions: np.ndarray) -> ShardStep:
        """Advance every design by one control step (no auto-reset)."""

    def _render(self, index: int, width: int, height: int) -> np.ndarray | None:
        return None


class SnapshotEnv(abc.ABC):
    """The optional capability of a ``gymnasium.Env`` in a batch: hand over its state and take it back.

    Mix it into an env class (``class MyEnv(SnapshotEnv, gym.Env)``) so that batches of the env
    snapshot (:meth:`DesignBatchEnv.snapshot`); the batch saves the env's ``np_random`` itself.
    """

    @abc.abstractmethod
    def snapshot_state(self) -> dict[str, Any]:
        """What the env's next steps depend on besides ``np_random``: numbers, strings, numpy arrays,
        lists and dicts (copies, not views of live buffers)."""

    @abc.abstractmethod
    def restore_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`snapshot_state`, on an env built for the same design."""


class EnvWorker(BatchWorker):
    """A shard of ``gymnasium.Env``, one per design, stepped one after the other.

    Actions arrive in [-1, 1] and are rescaled to each env's Box bounds (an env with another action
    space is refused). An env whose ``info``
    contains ``unstable=True`` ends its episode flagged. Env ``j`` of a shard that starts at global
    index ``offset`` resets with seed ``seed + offset + j``, so a batch's numbers do not depend on how
    it is cut into shards. The shard snapshots where every env is a :class:`SnapshotEnv`.

    Args:
        envs: One environment per design.
        offset: Global index of the first env.
    """

    def __init__(self, envs: Sequence[gym.Env], offset: int = 0) -> None:
        self.envs = list(envs)
        self.offset = int(offset)
        self._obs_sizes = [int(np.prod(e.observation_space.shape or ())) for e in self.envs]
        self._act_sizes = [int(np.prod(e.action_space.shape or ())) for e in self.envs]
        self._obs = np.zeros((len(self.envs), max(self._obs_sizes)), dtype=np.float32)
        # per-env action rescaling from [-1, 1] to the Box bounds, precomputed: step() is the hot loop
        self._act_low: list[np.ndarray] = []
        self._act_half_range: list[np.ndarray] = []
        for i, env in enumerate(self.envs):
            space = env.action_space
            if not isinstance(space, gym.spaces.Box) or not space.is_bounded("both"):
                from coopt_core.errors import IncompatibleComponentsError

                raise IncompatibleComponentsError(
                    f"A batch's envs take actions in [-1, 1], rescaled to their action space's bounds; env "
                    f"{offset + i} ({type(env.unwrapped).__name__}) has the action space {space}. Give the env a "
                    "gymnasium.spaces.Box with finite low and high."
                )
            low = np.asarray(space.low, dtype=np.float64).reshape(-1)
            self._act_low.append(low)
            self._act_half_range.append(0.5 * (np.asarray(space.high, dtype=np.float64).reshape(-1) - low))

    def _put(self, i: int, obs: Any) -> None:
        flat = np.asarray(obs, dtype=np.float32).reshape(-1)
        self._obs[i, : flat.size] = flat

    def _sizes(self) -> tuple[Sequence[int], Sequence[int]]:
        return self._obs_sizes, self._act_sizes

    def _reset(self, seed: int | None) -> np.ndarray:
        for i, env in enumerate(self.envs):
            obs, _ = env.reset(seed=None if seed is None else seed + self.offset + i)
            self._put(i, obs)
        return self._obs.copy()

    def _reset_some(self, indices: np.ndarray) -> np.ndarray:
        for i in indices:
            obs, _ = self.envs[int(i)].reset()
            self._put(int(i), obs)
        return self._obs[indices]

    def _step(self, actions: np.ndarray) -> ShardStep:
        n = len(self.envs)
        reward = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        unstable = np.zeros(n, dtype=bool)
        clipped = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        for i, env in enumerate(self.envs):
            a = self._act_low[i] + (clipped[i, : self._act_sizes[i]] + 1.0) * self._act_half_range[i]
            obs, r, term, trunc, info = env.step(a.reshape(env.action_space.shape))
            self._put(i, obs)
            reward[i] = float(r)
            terminated[i], truncated[i] = bool(term), bool(trunc)
            unstable[i] = bool(info.get("unstable", False))
        return ShardStep(self._obs.copy(), reward, terminated, truncated, unstable)

    def _snapshot(self) -> list[Any] | None:
        if not all(isinstance(env, SnapshotEnv) for env in self.envs):
            return None
        return [{"env": env.snapshot_state(), "np_random": env.np_random.bit_generator.state}
                for env in self.envs if isinstance(env, SnapshotEnv)]

    def _restore(self, snapshots: list[Any]) -> None:
        if not all(isinstance(env, SnapshotEnv) for env in self.envs):
            raise ConfigError(f"A snapshot of {len(self.envs)} envs cannot be restored: "
                              f"{type(self.envs[0]).__name__} and the others must all be SnapshotEnv.")
        for env, snap in zip(self.envs, snapshots):
            assert isinstance(env, SnapshotEnv)
            what = f"a {type(env).__name__}"
            rng = snapshot_part(snap, "np_random", dict, what)
            try:
                env.np_random.bit_generator.state = rng
            except (TypeError, ValueError, KeyError) as exc:
                raise ConfigError(f"The snapshot of {what} holds a random state that does not fit: {exc}") from None
            env.restore_state(snapshot_part(snap, "env", dict, what))

    def _render(self, index: int, width: int, height: int) -> np.ndarray | None:
        env = self.envs[index]
        if env.render_mode != "rgb_array":
            return None
        frame = env.render()
        return None if frame is None else np.asarray(frame)

    def close(self) -> None:
        for env in self.envs:
            env.close()


def split(n: int, parts: int) -> list[slice]:
    """``parts`` contiguous slices covering ``range(n)`` as evenly as possible (no empty ones)."""
    parts = max(1, min(parts, n))
    bounds = np.linspace(0, n, parts + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


class ShardedDesignBatchEnv(DesignBatchEnv):
    """``n`` designs cut into contiguous shards, each stepped by a :class:`BatchWorker` on an executor.

    Stepping and resets give the same numbers however the designs are cut (workers derive every seed
    from a design's global index), only the shards run at once, e.g. one process per core.

    Args:
        designs: All designs, in batch order.
        features: Their feature vectors.
        workers: One picklable factory per shard, called where the shard runs, returning its worker.
        slices: The shards' contiguous slices of ``designs`` (see :func:`split`), one per factory.
        executor: Where the shards run (see :mod:`coopt_core.executor`).
        seed: Seed of the first reset.
    """

    def __init__(self, designs: Sequence[Design], features: Sequence[np.ndarray],
                 workers: Sequence[Callable[[], BatchWorker]], slices: Sequence[slice], executor: Executor,
                 seed: int | None = None) -> None:
        if len(workers) != len(slices):
            raise ValueError(f"{len(workers)} worker factories for {len(slices)} shards")
        self.designs = list(designs)
        self.features = np.stack([np.asarray(f, dtype=np.float32).reshape(-1) for f in features])
        self.slices = list(slices)
        self.executor = executor
        self._closed = True
        executor.start(list(workers))
        self._closed = False
        sizes = executor.call("sizes", [()] * len(self.slices))
        obs_sizes = np.concatenate([s[0] for s in sizes])
        act_sizes = np.concatenate([s[1] for s in sizes])
        self.obs_mask = np.arange(obs_sizes.max())[None, :] < obs_sizes[:, None]
        self.act_mask = np.arange(act_sizes.max())[None, :] < act_sizes[:, None]
        self._seed = seed

    def _gather(self, parts: list[np.ndarray]) -> np.ndarray:
        out = np.zeros((self.num_envs, self.obs_dim), dtype=np.float32)
        for s, part in zip(self.slices, parts):
            out[s, : part.shape[1]] = part
        return out

    def _reset(self, seed: int | None) -> np.ndarray:
        seed = self._seed if seed is None else seed
        return self._gather(self.executor.call("reset", [(seed,)] * len(self.slices)))

    def _step(self, actions: np.ndarray) -> BatchStep:
        steps = self.executor.call("step", [(actions[s],) for s in self.slices])
        episodes = [EpisodeRecord(s.start + e.index, e.ret, e.length, e.unstable)
                    for s, st in zip(self.slices, steps) for e in st.episodes]
        return BatchStep(
            self._gather([st.obs for st in steps]), np.concatenate([st.reward for st in steps]),
            np.concatenate([st.terminated for st in steps]), np.concatenate([st.truncated for st in steps]),
            self._gather([st.final_obs for st in steps]), episodes,
        )

    def _snapshot(self) -> dict[str, Any] | None:
        shards = self.executor.call("snapshot", [()] * len(self.slices))
        if any(s is None for s in shards):
            return None
        return {"format": SNAPSHOT_FORMAT, "designs": [d for s in shards for d in s]}

    def _restore(self, snapshot: dict[str, Any]) -> None:
        designs = snapshot_part(snapshot, "designs", list, f"a batch of {self.num_envs} designs")
        if len(designs) != self.num_envs:
            raise ConfigError(f"The snapshot holds {len(designs)} designs' episodes; this batch has {self.num_envs} "
                              "designs (a snapshot of another batch).")
        self.executor.call("restore", [(designs[s],) for s in self.slices])  # per design: any cut fits

    def _render(self, index: int, width: int, height: int) -> np.ndarray | None:
        for k, s in enumerate(self.slices):
            if s.start <= index < s.stop:
                return self.executor.call_one(k, "render", (index - s.start, width, height))
        raise IndexError(index)

    def close(self) -> None:
        if not self._closed:
            self.executor.close()
            self._closed = True


class SerialDesignBatchEnv(ShardedDesignBatchEnv):
    """A batch of ready-made ``gymnasium.Env``, stepped in this process (one :class:`EnvWorker`).

    Args:
        envs: One environment per design.
        designs: The designs.
        features: The designs' feature vectors.
        seed: Seed of the first reset (env ``i`` resets with ``seed + i``).
    """

    def __init__(self, envs: Sequence[gym.Env], designs: Sequence[Design], features: Sequence[np.ndarray],
                 seed: int | None = None) -> None:
        from coopt_core.executor import InlineExecutor

        worker = EnvWorker(envs)
        self.envs = worker.envs
        super().__init__(designs, features, [lambda: worker], [slice(0, len(worker.envs))], InlineExecutor(), seed)


class PaddedBatchEnv(DesignBatchEnv):
    """A batch whose observations and actions are padded to fixed sizes, e.g. to the bound a
    simulator declares for a space (:meth:`~coopt_core.simulator.EpisodicSimulator.padded_sizes`),
    so that one policy sees every batch at the same size.

    Args:
        env: The batch to wrap (closed with this one).
        obs_dim: Observation size to pad to (at least the batch's).
        act_dim: Action size to pad to (at least the batch's).

    Raises:
        ValueError: If the batch is larger than the sizes.
    """

    def __init__(self, env: DesignBatchEnv, obs_dim: int, act_dim: int) -> None:
        if env.obs_dim > obs_dim or env.act_dim > act_dim:
            raise ValueError(
                f"A batch with observations of size {env.obs_dim} and actions of size {env.act_dim} does not fit "
                f"the padded sizes {obs_dim} and {act_dim}."
            )
        self.env = env
        self.designs = env.designs
        self.features = env.features
        self.obs_mask = np.zeros((env.num_envs, obs_dim), dtype=bool)
        self.obs_mask[:, : env.obs_dim] = env.obs_mask
        self.act_mask = np.zeros((env.num_envs, act_dim), dtype=bool)
        self.act_mask[:, : env.act_dim] = env.act_mask

    @property
    def device(self) -> torch.device | None:
        """The wrapped batch's (its tensors are padded with torch, on that device)."""
        return self.env.device

    def _pad(self, obs: Any) -> Any:
        if isinstance(obs, torch.Tensor):
            return torch.nn.functional.pad(obs.to(torch.float32), (0, self.obs_dim - obs.shape[1]))
        out = np.zeros((obs.shape[0], self.obs_dim), dtype=np.float32)
        out[:, : obs.shape[1]] = obs
        return out

    def _reset(self, seed: int | None) -> np.ndarray:
        return self._pad(self.env.reset(seed=seed))

    def _step(self, actions: Any) -> BatchStep:
        st = self.env.step(actions[:, : self.env.act_dim])
        return BatchStep(self._pad(st.obs), st.reward, st.terminated, st.truncated, self._pad(st.final_obs),
                         st.episodes)

    def _render(self, index: int, width: int, height: int) -> np.ndarray | None:
        return self.env.render(index, width, height)

    def _snapshot(self) -> dict[str, Any] | None:
        return self.env._snapshot()

    def _restore(self, snapshot: dict[str, Any]) -> None:
        self.env._restore(snapshot)

    def close(self) -> None:
        self.env.close()
