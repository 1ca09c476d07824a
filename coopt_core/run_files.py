"""Reading a run directory's text files, and checking where a run will write, with clear errors.

A damaged ``config.yaml`` or ``summary.json`` (a crash while it was written, a stray edit, a full
disk) is a :class:`~coopt_core.errors.ConfigError` that names the file and the place of the damage,
never a raw YAML or JSON traceback. :func:`check_output_dirs` refuses a ``hydra.run.dir`` or
``hydra.sweep.dir`` that cannot be created before Hydra tries to.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from coopt_core.errors import ConfigError, CooptError

OUTPUT_DIR_KEYS = ("hydra.run.dir", "hydra.sweep.dir")
"""The overrides naming where a run (or a sweep) writes."""
_OUTPUT_DIR = re.compile(r"^(?:\+\+|\+)?(hydra\.(?:run|sweep)\.dir)=(.*)$")


def read_json(path: str | Path) -> Any:
    """Parse a JSON file, naming the file and the line and column of a syntax error.

    Raises:
        ConfigError: For a file that cannot be read or is not valid JSON.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"Cannot read '{path}': {_reason(exc)}.") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        state = "is empty" if not text.strip() else (
            f"is not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno}; "
            f"{'it ends early, probably truncated' if exc.pos >= len(text.rstrip()) else 'damaged or edited'})")
        raise ConfigError(f"'{path}' {state}.") from None


def read_config(path: str | Path) -> DictConfig:
    """Load a run's ``config.yaml``, naming the file and the place of a YAML error.

    Raises:
        ConfigError: For a file that cannot be read, is not valid YAML, or is not a mapping.
    """
    path = Path(path)
    fix = ("It was damaged (a crash while it was written, or an edit); correct it by hand, or restore it "
           "from the run's .hydra/ files or a copy.")
    try:
        cfg = OmegaConf.load(path)
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"Cannot read '{path}': {_reason(exc)}.") from None
    except Exception as exc:  # noqa: BLE001 - yaml's and OmegaConf's errors share no useful base
        raise ConfigError(f"'{path}' is not a valid config: {yaml_problem(exc)}. {fix}") from None
    if not isinstance(cfg, DictConfig):
        raise ConfigError(f"'{path}' is not a valid config: it holds a {type(cfg).__name__}, not a mapping of "
                          f"settings. {fix}")
    return cfg


def yaml_problem(exc: Exception) -> str:
    """The problem and its place from a YAML or OmegaConf error, in one line."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).split("\n")[0]
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{problem}{where}"


def _reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror[:1].lower() + exc.strerror[1:]
    return f"{type(exc).__name__}: {exc}"


HYDRA_RESOLVERS = ("now", "hydra", "python_version")
"""Resolvers Hydra registers when it starts (after this check runs)."""


def check_output_dirs(overrides: Sequence[str]) -> None:
    """Refuse a ``hydra.run.dir=`` or ``hydra.sweep.dir=`` override that cannot be made a directory.

    Its interpolations must name keys of the run config (``${space.name}``, ``${seed}``), Hydra's
    own (``${hydra.job.num}``) or a known resolver (``${now:%H-%M-%S}``). Of the path, the part before
    the first interpolation is checked: its nearest existing ancestor must be a directory coopt can
    write into.

    Raises:
        CooptError: Naming the override, the path or key in the way and what to do.
    """
    for override in overrides:
        m = _OUTPUT_DIR.match(override)
        if not m or not m.group(2):
            continue
        key, value = m.group(1), m.group(2).strip("'\"")
        if "${" in value:
            _check_interpolations(key, value, [o for o in overrides if not _OUTPUT_DIR.match(o)])
        literal = value.split("${")[0]
        if not literal:
            continue
        # With an interpolation after it, the literal part's last name is only a prefix of a name.
        ancestor = Path(literal) if literal == value or literal.endswith("/") else Path(literal).parent
        while not ancestor.exists() and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        problem = None
        if ancestor.exists() and not ancestor.is_dir():
            problem = f"'{ancestor}' is a file, not a directory"
        elif ancestor.is_dir() and not os.access(ancestor, os.W_OK | os.X_OK):
            problem = f"the directory '{ancestor}' is not writable"
        if problem:
            raise CooptError(
                f"{key}={value} cannot be created: {problem}. Nothing was written; choose another directory, "
                f"e.g. {key}=runs/my_run."
            )


def _check_interpolations(key: str, value: str, overrides: Sequence[str]) -> None:
    """Refuse an interpolation in an output directory that will not resolve (Hydra would fail with a traceback)."""
    example = f"e.g. {key}=runs/${{space.name}}_${{seed}} or {key}=runs/${{now:%Y-%m-%d_%H-%M-%S}}"
    if value.count("${") != value.count("}"):
        raise CooptError(f"{key}={value} has an unclosed interpolation ('${{' without '}}'); {example}.")
    for resolver in re.findall(r"\$\{\s*([\w.]+)\s*:", value):
        if resolver not in HYDRA_RESOLVERS and not OmegaConf.has_resolver(resolver):
            raise CooptError(f"{key}={value} calls the resolver '{resolver}', which does not exist; {example}.")
    refs = [r.strip() for r in re.findall(r"\$\{([^}:]*)\}", value)]
    refs = [r for r in refs if not r.startswith(("hydra.", "."))]
    if not refs:
        return
    from coopt_core.config import compose_resolved

    try:
        cfg = compose_resolved(list(overrides))
    except Exception:  # noqa: BLE001 - a config that does not compose is reported by Hydra itself
        return
    for ref in refs:
        try:
            found = OmegaConf.select(cfg, ref, default=_ABSENT, throw_on_resolution_failure=True)
        except Exception as exc:  # noqa: BLE001 - OmegaConf's resolution errors share no useful base
            raise CooptError(f"{key}={value} refers to '{ref}', whose value does not resolve: "
                             f"{str(exc).splitlines()[0]}. Correct '{ref}' or choose another directory.") from None
        if found is _ABSENT:
            raise CooptError(
                f"{key}={value} refers to '{ref}', which the run config does not have; {example}. "
                "'coopt run --cfg job' shows the config's keys."
            )


_ABSENT = object()
