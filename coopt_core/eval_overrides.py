"""Changed simulator and task settings for ``coopt eval``: transfer evaluation of a finished run.

A run's design and controller are evaluated under settings it was not trained with, e.g. the full-order
model instead of the reduction it trained on (``coopt eval RUN sim.mode=full``), another friction
(``sim.friction=0.8``) or a longer episode (``task.episode_seconds=40``). Only the simulator and the
task may change: the space, the algorithm and the controller must stay those the checkpoint holds.
``+GROUP.KEY=VALUE`` adds a key the run's config lacks (a setting the component gained after the
run); the component itself then checks it, as for a new run.

Every eval file records the progress of the checkpoint it evaluated (:func:`checkpoint_progress`), so
the evaluation of a run that was unfinished then stays recognizable after the run is resumed.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig, OmegaConf

from coopt_core.errors import ConfigError, did_you_mean

if TYPE_CHECKING:
    from coopt_core.algorithm import Algorithm

EVAL_GROUPS = ("sim", "task")
_MISSING = object()


def _parse(override: str) -> tuple[str, object, bool]:
    """``[+]GROUP.KEY=VALUE`` as ``(dotted key, value, adds)``; the value is parsed by OmegaConf's YAML rules."""
    key, sep, text = override.partition("=")
    key = key.strip()
    adds = key.startswith("+")
    key = key[1:] if adds else key
    if not sep or not key:
        raise ConfigError(
            f"'{override}' is not a setting change. coopt eval takes GROUP.KEY=VALUE for an existing key "
            f"of {' or '.join(EVAL_GROUPS)}, e.g. sim.mode=full."
        )
    try:
        value = OmegaConf.select(OmegaConf.from_dotlist([f"value={text}"]), "value")
    except Exception:  # noqa: BLE001 - anything OmegaConf cannot parse stays the literal text
        value = text
    return key, value, adds


def _check_key(cfg: DictConfig, key: str, adds: bool) -> None:
    group, _, rest = key.partition(".")
    if group not in EVAL_GROUPS or not rest:
        raise ConfigError(
            f"coopt eval cannot change '{key}': only the simulator and the task may differ from training "
            f"({', '.join(g + '.KEY=VALUE' for g in EVAL_GROUPS)}); the space, algorithm and controller are "
            "those of the checkpoint. Start a new run to change them."
        )
    if cfg.get(group) is None:
        raise ConfigError(f"This run has no '{group}' settings, so '{key}' cannot be changed.")
    if rest == "name" or rest.startswith("name."):
        raise ConfigError(
            f"coopt eval changes settings of the run's {group} ('{cfg[group].get('name')}'), not the component "
            f"itself; '{key}' is not allowed."
        )
    parent_path, _, leaf = key.rpartition(".")
    parent = OmegaConf.select(cfg, parent_path, default=_MISSING)
    if adds and isinstance(parent, DictConfig):
        if leaf in parent:
            raise ConfigError(f"The run's config already has '{key}'; change it with '{key}=...' (no '+').")
        return
    if not isinstance(parent, DictConfig) or leaf not in parent:
        options = sorted(str(k) for k in parent.keys()) if isinstance(parent, DictConfig) else []
        raise ConfigError(
            f"The run's config has no key '{key}'.{did_you_mean(leaf, options)} "
            f"Valid keys of {parent_path}: {', '.join(options) or '(none)'} "
            f"('+{key}=...' adds a key the run predates)."
        )


def apply_eval_overrides(cfg: DictConfig, overrides: list[str]) -> tuple[DictConfig, str]:
    """A copy of a run's config with ``sim.*`` / ``task.*`` overrides applied.

    Args:
        cfg: The run's resolved config (left unchanged).
        overrides: ``GROUP.KEY=VALUE`` strings, each key already in the run's config, or
            ``+GROUP.KEY=VALUE`` for one it lacks.

    Returns:
        ``(changed copy, file-name tag)``; the tag is ``""`` without overrides, else ``"_"`` plus the
        overrides joined with ``_`` (characters outside ``[A-Za-z0-9._=-]`` replaced by ``-``).

    Raises:
        ConfigError: A malformed override, a group other than ``sim`` and ``task``, a component name, a
            key the run's config does not have (with the valid keys), or ``+`` on one it has.
    """
    out = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    assert isinstance(out, DictConfig)
    for override in overrides:
        key, value, adds = _parse(override)
        _check_key(out, key, adds)
        OmegaConf.update(out, key, value, merge=False)
    tag = "".join("_" + re.sub(r"[^A-Za-z0-9._=-]", "-", o.lstrip("+")) for o in overrides)
    return out, tag


def checkpoint_progress(algo: Algorithm) -> dict[str, Any]:
    """How far the run of a loaded checkpoint had got, for ``coopt eval``'s files.

    Args:
        algo: The algorithm with the checkpoint loaded.

    Returns:
        ``{"done", "total", "unit", "finished"}``: the budget spent and the whole budget in ``unit``
        (:attr:`~coopt_core.algorithm.Algorithm.progress_unit`), and whether the budget was spent.
    """
    done, total = algo.progress()
    return {"done": int(done), "total": int(total), "unit": algo.progress_unit, "finished": bool(algo.finished)}


__all__ = ["EVAL_GROUPS", "apply_eval_overrides", "checkpoint_progress"]
