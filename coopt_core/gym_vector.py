"""Gymnasium's API over coopt: a ``VectorEnv`` over a design batch, and the checks of the ``coopt/...`` ids.

Plugins register gymnasium ids whose ``entry_point`` builds one env and whose ``vector_entry_point``
builds a :class:`DesignBatchVectorEnv`, so that ``gym.make_vec(id, num_envs=n,
vectorization_mode="vector_entry_point", designs=[...])`` steps the simulator's own batch of
different designs (its engine workers, shards and executors) through gymnasium's vector API.

The helpers below are shared by those entry points: the keyword check (a misspelt keyword is a
:class:`~coopt_core.errors.ConfigError` with "Did you mean ...?"; a misspelt key of a design dict is
the design space's own error) and the episode length. An id's episode length is gymnasium's ``max_episode_steps``: the
entry point builds its task without a limit of its own (:data:`NO_LIMIT`) and gymnasium's
``TimeLimit`` (``gym.make``) or the batch's task (``gym.make_vec``) ends the episode.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from coopt_core.batch import DesignBatchEnv
from coopt_core.design_space import Design
from coopt_core.device import to_numpy
from coopt_core.errors import ConfigError, did_you_mean

NO_LIMIT = 2**31 - 1
"""Episode length of a task built for a gymnasium id: longer than any episode (gymnasium's limit ends it)."""


class DesignBatchVectorEnv(VectorEnv):
    """A gymnasium ``VectorEnv`` over a :class:`~coopt_core.batch.DesignBatchEnv` of different designs.

    Sub-env ``i`` is design ``i`` of the batch. Observations are padded to the batch's largest
    design (:attr:`obs_mask` says which entries are real), actions likewise (:attr:`act_mask`;
    padding is ignored; observations are unbounded, as designs differ). Episodes reset in the same
    step (``AutoresetMode.SAME_STEP``): where an episode ends, ``infos["final_obs"][i]`` is its last
    observation and ``infos["final_info"]`` holds its ``episode_return``, ``episode_length`` and
    whether the simulation diverged (``unstable``), with ``_key`` masks as in gymnasium (so
    gymnasium's vector ``RecordEpisodeStatistics`` can add its ``episode`` key).

    Seeds: ``reset(seed=s)`` resets design ``i`` from a seed derived from ``s`` and ``i`` by the
    simulator (as in a coopt run); the first ``reset()`` without a seed uses the batch's seed, later
    ones draw a seed from :attr:`np_random`.

    Args:
        batch: The batch (closed with this env).
        action_low: Lower bound of every action entry (the sub-envs' ``Box`` low).
        action_high: Upper bound of every action entry; actions are mapped from ``[low, high]`` to
            the batch's ``[-1, 1]``.
        seed: The batch's seed (seeds :attr:`np_random` too).
        render_mode: None or ``"rgb_array"`` (``render()`` returns one frame per design).
        width: Frame width.
        height: Frame height.

    Raises:
        ConfigError: For a render mode other than None or ``"rgb_array"``, or bounds with low >= high.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"]}

    def __init__(self, batch: DesignBatchEnv, action_low: float = -1.0, action_high: float = 1.0,
                 seed: int | None = None, render_mode: str | None = None, width: int = 320,
                 height: int = 240) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"A design batch renders 'rgb_array' frames; got render_mode={render_mode!r}.")
        if not float(action_low) < float(action_high):
            raise ConfigError(f"Action bounds need low < high; got [{action_low}, {action_high}].")
        self.batch = batch
        self.num_envs = batch.num_envs
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self._low, self._high = float(action_low), float(action_high)
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (batch.obs_dim,), dtype=np.float32)
        self.single_action_space = gym.spaces.Box(self._low, self._high, (batch.act_dim,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._seed = seed
        self._was_reset = False
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)

    @property
    def designs(self) -> list[Design]:
        """The designs, in sub-env order."""
        return self.batch.designs

    @property
    def features(self) -> np.ndarray:
        """The designs' feature vectors ``(num_envs, feature_dim)``."""
        return self.batch.features

    @property
    def obs_mask(self) -> np.ndarray:
        """``(num_envs, obs_dim)`` booleans, True where an observation entry is real."""
        return self.batch.obs_mask

    @property
    def act_mask(self) -> np.ndarray:
        """``(num_envs, act_dim)`` booleans, True where an action entry is used."""
        return self.batch.act_mask

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every design; return observations ``(num_envs, obs_dim)`` and an empty info dict.

        Raises:
            ConfigError: For a seed that is not one int (e.g. a list), or for options.
        """
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
            raise ConfigError(
                f"A design batch takes one int seed (design i draws from a seed derived from it and i); got {seed!r}."
            )
        if options:
            raise ConfigError(f"A design batch takes no reset options; got {options!r}.")
        super().reset(seed=None if seed is None else int(seed))
        if seed is None:
            seed = self._seed if not self._was_reset else int(self.np_random.integers(2**31 - 1))
        self._was_reset = True
        return to_numpy(self.batch.reset(seed=seed)), {}  # gymnasium's API is numpy, whatever the batch's device

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Apply ``actions`` ``(num_envs, act_dim)`` within the action bounds; auto-reset ended episodes.

        Raises:
            ValueError: For actions of another shape.
        """
        a = np.asarray(actions, dtype=np.float64)
        if (self._low, self._high) != (-1.0, 1.0):
            a = 2.0 * (a - self._low) / (self._high - self._low) - 1.0
        st = self.batch.step(a)
        if self.batch.device is not None:  # a device batch's tensors, back on the host for gymnasium
            st = dataclasses.replace(st, obs=to_numpy(st.obs), reward=to_numpy(st.reward),
                                     terminated=to_numpy(st.terminated), truncated=to_numpy(st.truncated),
                                     final_obs=to_numpy(st.final_obs))
        infos: dict[str, Any] = {}
        done = st.terminated | st.truncated
        if done.any():
            final = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final[i] = st.final_obs[i]
            infos["final_obs"], infos["_final_obs"] = final, done.copy()
            ret, length = np.zeros(self.num_envs), np.zeros(self.num_envs, dtype=np.int64)
            unstable = np.zeros(self.num_envs, dtype=bool)
            for e in st.episodes:
                ret[e.index], length[e.index], unstable[e.index] = e.ret, e.length, e.unstable
            infos["final_info"] = {"episode_return": ret, "episode_length": length, "unstable": unstable,
                                   "_episode_return": done.copy(), "_episode_length": done.copy(),
                                   "_unstable": done.copy()}
            infos["_final_info"] = done.copy()
        return (st.obs, st.reward.astype(np.float64), st.terminated.copy(), st.truncated.copy(), infos)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame per design (None where the simulator cannot render, or without ``render_mode``)."""
        if self.render_mode != "rgb_array":
            return None
        frames = []
        for i in range(self.num_envs):
            frame = self.batch.render(i, self.width, self.height)
            if frame is None:
                return None
            frames.append(frame)
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        self.batch.close()


def episode_limit(max_episode_steps: int | None) -> int:
    """The task's step limit for gymnasium's ``max_episode_steps`` (None or -1: no limit).

    Raises:
        ConfigError: For a value that is not a positive int, None or -1.
    """
    if max_episode_steps is None or max_episode_steps == -1:
        return NO_LIMIT
    if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer)) \
            or max_episode_steps < 1:
        raise ConfigError(f"max_episode_steps must be an int >= 1 (or -1: no limit); got {max_episode_steps!r}.")
    return int(max_episode_steps)


def named_parameters(factory: Callable[..., Any]) -> list[str]:
    """The named parameters of a class's ``__init__`` or a function (not ``self``, ``*args``, ``**kwargs``)."""
    target = factory.__init__ if inspect.isclass(factory) else factory  # type: ignore[misc]
    return [p.name for p in inspect.signature(target).parameters.values()
            if p.name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def parameter_default(factory: Callable[..., Any], name: str) -> Any:
    """The default value of parameter ``name`` of a class's ``__init__`` or a function."""
    target = factory.__init__ if inspect.isclass(factory) else factory  # type: ignore[misc]
    return inspect.signature(target).parameters[name].default


def check_keywords(env_id: str, given: Iterable[str], own: Sequence[str], task: str, task_params: Sequence[str],
                   refused: Mapping[str, str] | None = None) -> None:
    """Refuse a keyword of ``gym.make(env_id, ...)`` that neither the env nor its task takes.

    Args:
        env_id: The gymnasium id (named in the message).
        given: The keywords given to the task (those the entry point did not take itself).
        own: The entry point's own keywords (``design``, ``seed``, ...), offered as suggestions.
        task: The task's registered name.
        task_params: The task's parameters (those in ``own`` are the entry point's).
        refused: Task parameters an id does not take, each with the sentence that says what to use.

    Raises:
        ConfigError: Naming the first bad keyword, the closest valid one and the valid ones.
    """
    refused = dict(refused or {})
    offered = [p for p in task_params if p not in refused and p not in own]
    valid = [*own, *offered]
    for key in given:
        if key in refused:
            raise ConfigError(f"{env_id} does not take '{key}': {refused[key]}")
        if key not in valid:
            task_list = ", ".join(offered) or "(none)"
            raise ConfigError(
                f"{env_id} has no keyword '{key}'.{did_you_mean(key, valid)} Its keywords: {', '.join(own)}; "
                f"and the parameters of task '{task}': {task_list}."
            )


def batch_designs(env_id: str, num_envs: int, design: Any, designs: Sequence[Any] | None) -> list[Any]:
    """The design values of a vector env: ``designs`` (one sub-env each) or ``num_envs`` copies of ``design``.

    Raises:
        ConfigError: For both ``design`` and ``designs``, an empty list, or a ``num_envs`` other than
            1 or ``len(designs)``.
    """
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ConfigError(f"{env_id}: num_envs must be an int >= 1; got {num_envs!r}.")
    if designs is None:
        return [design] * int(num_envs)
    if design is not None:
        raise ConfigError(f"{env_id}: give design= (one design for every env) or designs= (one each), not both.")
    if isinstance(designs, (str, bytes, Mapping)) or len(designs) == 0:
        raise ConfigError(f"{env_id}: designs= must be a non-empty list of designs; got {designs!r}.")
    if num_envs not in (1, len(designs)):
        raise ConfigError(
            f"{env_id}: num_envs={num_envs} but {len(designs)} designs; one env per design (num_envs may be left out)."
        )
    return list(designs)
