"""Gymnasium registration: ``coopt/Grammar-mujoco-v0`` and ``coopt/Grammar-pybullet-v0``.

One robot of a graph grammar walking on the N-LIMB task (``nlimb_locomotion``)::

    import gymnasium as gym
    import coopt_grammar  # registers the ids
    env = gym.make("coopt/Grammar-mujoco-v0", design=17, terrain="gaps")
    envs = gym.make_vec("coopt/Grammar-mujoco-v0", vectorization_mode="vector_entry_point",
                        designs=[0, 1, 2, 3], seed=0)

Keywords:

- ``grammar``: a built-in grammar (``"hexapod"``, the default, or ``"quadruped"``: the spaces
  ``hexapod_grammar`` / ``quadruped_grammar`` with their configs) or a grammar YAML file (the space
  ``articulated_grammar`` with that grammar).
- ``design``: a derivation in the space's JSON form (``{"grammar": name, "rules": [rule names in
  preorder]}`` or the bare list of rule names), a :class:`~coopt_grammar.derivation.Derivation`,
  or an int ``i``: the design ``space.sample(1, numpy.random.default_rng([0, i]))[0]``, drawn
  uniformly from the grammar's designs with a seed fixed by ``i``. Default: the space's default
  design (for ``hexapod`` N-LIMB's hexapod).
- ``terrain``: ``"flat"``, ``"gaps"`` or ``"walls"`` (N-LIMB's three height fields; default flat).
- any other parameter of the task ``nlimb_locomotion`` (e.g. ``append_design=True``,
  ``resample_terrain=False``); ``seed``, ``render_mode`` (``"rgb_array"``), ``width``, ``height``.

Episodes last ``max_episode_steps`` (the task's 1000 control steps of 1/60 s unless
``gym.make(..., max_episode_steps=N)``). Observations and actions have the sizes of the design;
a vector env pads them to its largest design (``obs_mask``, ``act_mask``).
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import register, registry

from coopt_core.gym_vector import parameter_default
from coopt_grammar.task import NlimbLocomotionTask

SIMS = ("mujoco", "pybullet")
TASK = "nlimb_locomotion"
TERRAINS = {"flat": "flat_field", "gaps": "gaps", "walls": "walls"}
BUILTIN_SPACES = {"hexapod": "hexapod_grammar", "quadruped": "quadruped_grammar"}
FILE_SPACE = "articulated_grammar"
SAMPLE_SEED = 0
"""``design=i`` is drawn with ``numpy.random.default_rng([SAMPLE_SEED, i])``."""
MAX_EPISODE_STEPS: int = parameter_default(NlimbLocomotionTask, "max_steps")
"""The registered ``max_episode_steps``: the N-LIMB task's episode length."""

ENV_KEYWORDS = ("design", "grammar", "terrain", "seed", "render_mode", "width", "height")
VECTOR_KEYWORDS = ("num_envs", "design", "designs", "grammar", "terrain", "seed", "max_episode_steps", "render_mode",
                   "width", "height", "workers", "executor")
REFUSED = {"max_steps": "the episode length of a gymnasium id is gymnasium's max_episode_steps, "
                        "e.g. gym.make(id, max_episode_steps=500)."}


def space_for(grammar: str = "hexapod") -> Any:
    """The design space of ``grammar``: a built-in name or a grammar YAML file, with the space's config.

    Raises:
        UnknownComponentError: For a name that is neither a built-in grammar nor a file
            ("Did you mean ...?").
    """
    import yaml

    from coopt_core.registry import get_registry

    name = BUILTIN_SPACES.get(str(grammar), FILE_SPACE)
    params = yaml.safe_load((resources.files("coopt_grammar.conf") / "space" / f"{name}.yaml").read_text())
    params.pop("name", None)
    if name == FILE_SPACE:
        params["grammar"] = str(grammar)
    return get_registry().create("space", name, params)


def design_for(env_id: str, space: Any, design: Any) -> Any:
    """A design of ``space`` from the ``design=`` keyword (see the module docstring).

    Raises:
        ConfigError: For a negative index.
        InvalidDesignError: For a derivation the grammar does not generate, or a design dict with an unknown key.
    """
    from coopt_core.errors import ConfigError
    if design is None:
        return space.default()
    if isinstance(design, (int, np.integer)) and not isinstance(design, bool):
        if design < 0:
            raise ConfigError(f"{env_id}: design={design}: a sample index is an int >= 0.")
        return space.sample(1, np.random.default_rng([SAMPLE_SEED, int(design)]))[0]
    if isinstance(design, (dict, list, tuple)):
        return space.from_json(list(design) if isinstance(design, tuple) else design)
    return design


def _components(env_id: str, sim: str, grammar: str, terrain: str, sim_params: dict[str, Any],
                task_params: dict[str, Any], max_steps: int, own: tuple[str, ...]) -> tuple[Any, Any, Any]:
    from coopt_core.errors import unknown_name
    from coopt_core.gym_vector import check_keywords, named_parameters
    from coopt_core.registry import get_registry

    reg = get_registry()
    check_keywords(env_id, task_params, own, TASK, named_parameters(reg.get("task", TASK).factory), REFUSED)
    if terrain not in TERRAINS:
        raise unknown_name(f"terrain of {env_id}", terrain, TERRAINS)
    space = space_for(grammar)
    simulator = reg.create("sim", sim, sim_params)
    task = reg.create("task", TASK, {**task_params, "terrain": TERRAINS[terrain], "max_steps": max_steps})
    return space, simulator, task


def make_env(sim: str, design: Any = None, grammar: str = "hexapod", terrain: str = "flat", seed: int | None = None,
             render_mode: str | None = None, width: int = 320, height: int = 240, **task_params: Any) -> gym.Env:
    """Build the env of one grammar design (the entry point of both ids).

    The task has no step limit of its own: gymnasium's ``TimeLimit`` (``max_episode_steps``) ends episodes.

    Raises:
        ConfigError: For a render mode other than None or ``"rgb_array"``, a keyword that neither the
            env nor the task takes ("Did you mean ...?"), ``max_steps`` (use ``max_episode_steps``),
            a design dict with an unknown key.
        UnknownComponentError: For an unknown terrain or grammar, or a simulator that is not installed.
        InvalidDesignError: For a derivation the grammar does not generate, or a design dict with an unknown key.
    """
    from coopt_core.errors import ConfigError
    from coopt_core.gym_vector import NO_LIMIT

    env_id = f"coopt/Grammar-{sim}-v0"
    if render_mode not in (None, "rgb_array"):
        raise ConfigError(f"{env_id} renders 'rgb_array' frames; got render_mode={render_mode!r}.")
    space, simulator, task = _components(env_id, sim, grammar, terrain, {"width": width, "height": height},
                                         task_params, NO_LIMIT, ENV_KEYWORDS)
    return simulator.make_env(space, design_for(env_id, space, design), task, seed)


def make_vec_env(sim: str, num_envs: int = 1, design: Any = None, designs: list[Any] | None = None,
                 grammar: str = "hexapod", terrain: str = "flat", seed: int | None = None,
                 max_episode_steps: int | None = MAX_EPISODE_STEPS, render_mode: str | None = None, width: int = 320,
                 height: int = 240, workers: int | None = None, executor: str | None = None,
                 **task_params: Any) -> gym.vector.VectorEnv:
    """The simulator's batch of ``designs`` (or ``num_envs`` copies of ``design``) as a gymnasium ``VectorEnv``.

    The vector entry point of both ids; keywords as :func:`make_env`, plus ``num_envs``, ``designs``,
    ``max_episode_steps`` (None or -1: no limit) and the simulator's ``workers`` and ``executor``
    (None: its defaults). Design ``i`` resets from seed ``seed + 7919 i``
    (``coopt_robot.batch.RESET_SEED_STRIDE``), as a single env reset with that seed does. With
    ``resample_terrain`` (the task's default) on gaps or walls, the batch's obstacles are drawn from
    ``seed`` once, where a single env draws new ones every episode.

    Raises:
        ConfigError: As :func:`make_env`, and for a bad ``num_envs`` / ``designs`` pair.
    """
    from coopt_core.gym_vector import DesignBatchVectorEnv, batch_designs, episode_limit

    env_id = f"coopt/Grammar-{sim}-v0"
    values = batch_designs(env_id, num_envs, design, designs)
    sim_params: dict[str, Any] = {"width": width, "height": height}
    sim_params.update({k: v for k, v in (("workers", workers), ("executor", executor)) if v is not None})
    space, simulator, task = _components(env_id, sim, grammar, terrain, sim_params, task_params,
                                         episode_limit(max_episode_steps), VECTOR_KEYWORDS)
    batch = simulator.make_batch(space, [design_for(env_id, space, d) for d in values], task, seed)
    return DesignBatchVectorEnv(batch, seed=seed, render_mode=render_mode, width=width, height=height)


def register_envs() -> list[str]:
    """Register both ids (idempotent); return them."""
    ids = []
    for sim in SIMS:
        env_id = f"coopt/Grammar-{sim}-v0"
        if env_id not in registry:
            register(id=env_id, entry_point="coopt_grammar.gym_envs:make_env",
                     vector_entry_point="coopt_grammar.gym_envs:make_vec_env", kwargs={"sim": sim},
                     max_episode_steps=MAX_EPISODE_STEPS, disable_env_checker=False)
        ids.append(env_id)
    return ids


register_envs()
