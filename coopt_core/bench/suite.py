"""Benchmark suites: the YAML format, its validation, and the built-in suites.

A suite names design spaces, methods (an algorithm with its trainer, distribution and settings, as
Hydra overrides), seeds, a budget and the fresh-episode evaluation::

    description: Hopper, co-optimization against the default design
    budget: default                 # the budget group of every run (a space may change it)
    seeds: [0, 1, 2]
    overrides: [threads=1]          # every run
    evaluation: {seed: 1000, episodes: 10}    # coopt eval RUN --seed 1000 --episodes 10; null: none
    methods:
      coopt: {algorithm: coopt, overrides: [algorithm.warmup_steps=200000]}
      default_design: {algorithm: fixed_design}
      random_designs: {algorithm: random_search, seeds: [0], overrides: [algorithm.num_designs=10]}
    spaces:
      hopper:
        overrides: [algorithm.total_steps=1000000]
        methods: [coopt, default_design, random_designs]   # default: every method

``methods: applicable`` gives every space one method per registered algorithm whose components accept
it (:func:`applicable_algorithms`), and a space may then give overrides for some of them
(``methods: {coopt: [algorithm.total_steps=24]}``); ``spaces: all`` names every registered design
space, and ``all`` as a key beside explicit entries every space they do not name. Every key is
checked (unknown keys with "Did you mean"), and so is every component name, through the registry.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

import yaml

from coopt_core.errors import ConfigError, CooptError, did_you_mean, unknown_name
from coopt_core.registry import Registry
from coopt_core.resolution import budget_names
from coopt_core.run_files import yaml_problem

SUITE_KEYS = ("description", "budget", "seeds", "overrides", "evaluation", "equal_budget", "columns", "methods",
              "spaces")
METHOD_KEYS = ("algorithm", "trainer", "distribution", "overrides", "seeds", "equal_budget")
SPACE_KEYS = ("space", "sim", "task", "budget", "overrides", "methods", "evaluation", "columns")
EVALUATION_KEYS = ("seed", "episodes")
APPLICABLE = "applicable"
ALL_SPACES = "all"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_COLUMN = re.compile(r"^[A-Za-z_][\w.-]*$")
_OVERRIDE = re.compile(r"^(\+\+|\+|~)?[A-Za-z_][\w.@/-]*(=.*)?$")


@dataclass(frozen=True)
class Evaluation:
    """The fresh-episode evaluation of every finished run: ``coopt eval RUN --seed S --episodes N``."""

    seed: int
    episodes: int

    @property
    def file_name(self) -> str:
        """The file ``coopt eval`` writes for this protocol."""
        return f"eval_seed{self.seed}_episodes{self.episodes}.json"


@dataclass(frozen=True)
class Method:
    """One method: an algorithm with its components and settings.

    Attributes:
        name: The method's name in the suite (a leaderboard row).
        algorithm: The registered algorithm.
        trainer: The trainer, or None for the space's default.
        distribution: The design distribution, or None for the space's default.
        overrides: Further Hydra overrides of its runs.
        seeds: Its seeds, or None for the suite's.
        equal_budget: Whether its budget must equal the other methods' of the space (false for a
            method without a training budget, e.g. kNN or an expert's parameter sweep).
    """

    name: str
    algorithm: str
    trainer: str | None = None
    distribution: str | None = None
    overrides: tuple[str, ...] = ()
    seeds: tuple[int, ...] | None = None
    equal_budget: bool = True

    def run_overrides(self) -> list[str]:
        """The method's overrides: its components, then its settings."""
        out = [f"+algorithm={self.algorithm}"]
        out += [f"+{group}={name}" for group, name in (("trainer", self.trainer), ("distribution", self.distribution))
                if name is not None]
        return [*out, *self.overrides]


@dataclass(frozen=True)
class SpaceEntry:
    """One leaderboard: a design space (with its simulator, task and settings) and the methods run on it.

    Attributes:
        key: Its name in the suite (the leaderboard's and the output folder's).
        space: The registered design space.
        sim: The simulator, or None for the space's default.
        task: The task, or None for the space's default.
        budget: The budget group of its runs.
        overrides: Further Hydra overrides of its runs.
        methods: The methods run on it, each with overrides for this space only.
        evaluation: The fresh-episode evaluation of its runs, or None for none.
        columns: Keys of ``summary.json`` (dotted for nested ones, e.g. ``knn.rmse``) that its
            leaderboard shows beside the score, mean ± std over seeds.
    """

    key: str
    space: str
    sim: str | None
    task: str | None
    budget: str
    overrides: tuple[str, ...]
    methods: dict[str, tuple[str, ...]]
    evaluation: Evaluation | None
    columns: tuple[str, ...] = ()

    def run_overrides(self) -> list[str]:
        """The space's overrides: its components, the budget, then its settings."""
        out = [f"+space={self.space}"]
        out += [f"+{group}={name}" for group, name in (("sim", self.sim), ("task", self.task)) if name is not None]
        return [*out, f"budget={self.budget}", *self.overrides]


@dataclass
class Suite:
    """A validated benchmark suite.

    Attributes:
        name: The suite's name (the file name without ``.yaml``).
        path: The file it was read from.
        description: One line about it.
        seeds: The seeds of every method without its own.
        overrides: Hydra overrides of every run (before the space's and the method's).
        equal_budget: Whether budgets that differ between the methods of a space make ``coopt bench``
            fail (they are flagged in the leaderboard either way).
        methods: The methods by name.
        spaces: The spaces by key, in the file's order.
    """

    name: str
    path: Path
    description: str
    seeds: tuple[int, ...]
    overrides: tuple[str, ...]
    equal_budget: bool = True
    methods: dict[str, Method] = field(default_factory=dict)
    spaces: dict[str, SpaceEntry] = field(default_factory=dict)

    def seeds_of(self, method: str) -> tuple[int, ...]:
        """The seeds of ``method``."""
        own = self.methods[method].seeds
        return own if own is not None else self.seeds


def builtin_dir() -> Path:
    """Where the built-in suites live (``conf/bench_suites`` of the ``coopt_conf`` package)."""
    return Path(str(files("coopt_conf") / "bench_suites"))


def _suite_folder(config_dir: str) -> Path | None:
    """The ``bench_suites`` folder of a plugin's config directory (``pkg://package.sub`` or
    ``file://path``, as ``register_config_dirs`` returns them), or None where it names no folder."""
    if config_dir.startswith("pkg://"):
        package, _, sub = config_dir[len("pkg://"):].partition("/")
        try:
            root = Path(str(files(package)))
        except (ModuleNotFoundError, TypeError):
            return None
        return root / sub / "bench_suites" if sub else root / "bench_suites"
    if config_dir.startswith("file://"):
        return Path(config_dir[len("file://"):]) / "bench_suites"
    return None


def named_suites(registry: Registry | None = None) -> dict[str, Path]:
    """The suites that have names: coopt's own (``conf/bench_suites``) and, with ``registry``, those a
    plugin ships in the ``bench_suites/`` folder of a config directory it registers
    (``register_config_dirs``).

    Raises:
        ConfigError: Two suites of the same name (naming both files).
    """
    folders = [builtin_dir()]
    if registry is not None:
        folders += [f for f in map(_suite_folder, registry.config_dirs()) if f is not None]
    suites: dict[str, Path] = {}
    for folder in folders:
        for path in sorted(folder.glob("*.yaml")) if folder.is_dir() else []:
            if path.stem in suites and suites[path.stem].resolve() != path.resolve():
                raise ConfigError(
                    f"Two benchmark suites are named '{path.stem}': '{suites[path.stem]}' and '{path}'. Rename "
                    "one of the files (a suite's name is its file name), or run either by its path."
                )
            suites[path.stem] = path
    return suites


def suite_path(name_or_path: str, registry: Registry | None = None) -> Path:
    """The file of a named suite (see :func:`named_suites`) or of a user's path.

    Raises:
        UnknownComponentError: Neither a file nor a named suite (with "Did you mean").
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    named = named_suites(registry)
    if name_or_path in named:
        return named[name_or_path]
    if path.suffix in (".yaml", ".yml") or len(path.parts) > 1:
        raise ConfigError(f"The suite file '{path}' does not exist. Named suites: {', '.join(named)}.")
    raise unknown_name("benchmark suite", name_or_path, named,
                       "Give a suite's name or the path of a suite file (docs/bench.md).")


def load_suite(name_or_path: str, registry: Registry, checked: Callable[[str], bool] | None = None) -> Suite:
    """Read and validate a suite (a built-in name or a path).

    Args:
        name_or_path: A suite's name (``smoke``, or one a plugin ships) or the path of a YAML file.
        registry: The plugin registry, to check component names (and to find the applicable methods).
        checked: With ``methods: applicable``, the space keys whose applicable algorithms are looked
            for (default: all); the others get no methods (``--only space=...`` leaves them out).

    Raises:
        ConfigError: A file that does not parse (with its line and column), an unknown key (with "Did
            you mean"), a value of the wrong type, a method a space names that the suite lacks.
        UnknownComponentError: An unknown space, simulator, task, algorithm, trainer, distribution or
            budget, naming the entry and the valid names.
    """
    path = suite_path(name_or_path, registry)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"Cannot read the suite file '{path}': {exc}.") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"The suite file '{path}' is not valid YAML: {yaml_problem(exc)}.") from None
    return _Reader(path, registry, checked).suite(data)


class _Reader:
    """Validates a parsed suite file, naming the file and the entry of every mistake."""

    def __init__(self, path: Path, registry: Registry, checked: Callable[[str], bool] | None = None) -> None:
        self.path, self.registry, self.checked = path, registry, checked
        self.applicable_overrides: dict[str, dict[str, tuple[str, ...]]] = {}
        """With ``methods: applicable``: per space key, its overrides for some applicable algorithms."""

    def error(self, where: str, message: str) -> ConfigError:
        return ConfigError(f"In the suite file '{self.path}', {where}: {message}")

    def mapping(self, value: Any, where: str, keys: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(value, Mapping):
            raise self.error(where, f"expected a mapping with the keys {', '.join(keys)}; got {value!r}.")
        for key in value:
            if str(key) not in keys:
                raise self.error(where, f"unknown key '{key}'.{did_you_mean(str(key), keys)} Valid keys: "
                                        f"{', '.join(keys)}.")
        return {str(k): v for k, v in value.items()}

    def name(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or not _NAME.match(value):
            raise self.error(where, f"expected a name (letters, digits, '_', '-', '.'); got {value!r}.")
        return value

    def component(self, group: str, value: Any, where: str) -> str | None:
        if value is None:
            return None
        name = self.name(value, where)
        if group == "budget":
            if name not in budget_names():
                raise unknown_name(f"budget in {self.path} ({where})", name, budget_names())
            return name
        try:
            self.registry.get(group, name)
        except CooptError as exc:
            raise type(exc)(f"In the suite file '{self.path}', {where}: {exc}") from None
        return name

    def columns(self, value: Any, where: str) -> tuple[str, ...]:
        if value is None:
            return ()
        if not isinstance(value, list) or not all(isinstance(v, str) and _COLUMN.match(v) for v in value):
            raise self.error(where, "expected a list of summary.json keys, dotted for nested ones, such as "
                                    f"[distribution_entropy, knn.rmse]; got {value!r}.")
        return tuple(value)

    def overrides(self, value: Any, where: str) -> tuple[str, ...]:
        if value is None:
            return ()
        if not isinstance(value, list):
            raise self.error(where, f"expected a list of Hydra overrides such as [algorithm.total_steps=100000]; "
                                    f"got {value!r}.")
        out = []
        for item in value:
            text = str(item) if isinstance(item, (int, float, bool)) else item
            if not isinstance(text, str) or not _OVERRIDE.match(text):
                raise self.error(where, f"{item!r} is not a Hydra override (KEY=VALUE, +GROUP=NAME or ~KEY).")
            key = text.lstrip("+~").split("=", 1)[0]
            if key in ("seed", "hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir"):
                raise self.error(where, f"'{text}' sets '{key}', which the suite decides (seeds: [...]; the runs "
                                        "go to the suite's output directory, --out DIR).")
            out.append(text)
        return tuple(out)

    def seeds(self, value: Any, where: str) -> tuple[int, ...]:
        if not isinstance(value, list) or not value or not all(
                isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value):
            raise self.error(where, f"expected a non-empty list of whole numbers >= 0, e.g. [0, 1, 2]; got {value!r}.")
        if len(set(value)) != len(value):
            raise self.error(where, f"the seeds {value} repeat one.")
        return tuple(value)

    def evaluation(self, value: Any, where: str) -> Evaluation | None:
        if value is None:
            return None
        data = self.mapping(value, where, EVALUATION_KEYS)
        out = {}
        for key, default in (("seed", None), ("episodes", None)):
            v = data.get(key, default)
            if not isinstance(v, int) or isinstance(v, bool) or v < (0 if key == "seed" else 1):
                raise self.error(f"{where}.{key}", f"expected a whole number >= {0 if key == 'seed' else 1}; got "
                                                   f"{v!r}.")
            out[key] = v
        return Evaluation(**out)

    def method(self, name: str, value: Any) -> Method:
        where = f"methods.{name}"
        data = self.mapping(value, where, METHOD_KEYS)
        if "algorithm" not in data:
            raise self.error(where, "no 'algorithm'; name one, e.g. algorithm: coopt (see 'coopt list').")
        equal = data.get("equal_budget", True)
        if not isinstance(equal, bool):
            raise self.error(f"{where}.equal_budget", f"expected true or false; got {equal!r}.")
        algorithm = self.component("algorithm", data["algorithm"], f"{where}.algorithm")
        assert algorithm is not None
        return Method(
            name=name, algorithm=algorithm,
            trainer=self.component("trainer", data.get("trainer"), f"{where}.trainer"),
            distribution=self.component("distribution", data.get("distribution"), f"{where}.distribution"),
            overrides=self.overrides(data.get("overrides"), f"{where}.overrides"),
            seeds=None if data.get("seeds") is None else self.seeds(data["seeds"], f"{where}.seeds"),
            equal_budget=equal,
        )

    def space(self, key: str, value: Any, suite: dict[str, Any], methods: dict[str, Method] | None) -> SpaceEntry:
        where = f"spaces.{key}"
        data = self.mapping({} if value is None else value, where, SPACE_KEYS)
        space = self.component("space", data.get("space", key), f"{where}.space")
        assert space is not None
        evaluation = suite["evaluation"] if "evaluation" not in data else self.evaluation(
            data["evaluation"], f"{where}.evaluation")
        entry = SpaceEntry(
            key=key, space=space,
            sim=self.component("sim", data.get("sim"), f"{where}.sim"),
            task=self.component("task", data.get("task"), f"{where}.task"),
            budget=str(self.component("budget", data.get("budget", suite["budget"]), f"{where}.budget")),
            overrides=self.overrides(data.get("overrides"), f"{where}.overrides"),
            methods={}, evaluation=evaluation,
            columns=tuple(dict.fromkeys((*suite["columns"], *self.columns(data.get("columns"), f"{where}.columns")))),
        )
        if methods is None:  # methods: applicable
            if "methods" in data:
                self.applicable_overrides[key] = self.algorithm_overrides(data["methods"], f"{where}.methods")
            return entry
        entry.methods.update(self.space_methods(data.get("methods"), where, methods))
        return entry

    def space_methods(self, value: Any, where: str, methods: dict[str, Method]) -> dict[str, tuple[str, ...]]:
        if value is None:
            return {m: () for m in methods}
        if isinstance(value, list):
            value = {m: None for m in value}
        if not isinstance(value, Mapping) or not value:
            raise self.error(f"{where}.methods", "expected a list of the suite's methods, or a mapping of method to "
                                                 f"overrides for this space only; got {value!r}.")
        out = {}
        for name, extra in value.items():
            if name not in methods:
                raise self.error(f"{where}.methods", f"unknown method '{name}'.{did_you_mean(str(name), methods)} "
                                                     f"The suite's methods: {', '.join(methods)}.")
            out[str(name)] = self.overrides(extra, f"{where}.methods.{name}")
        return out

    def algorithm_overrides(self, value: Any, where: str) -> dict[str, tuple[str, ...]]:
        """With ``methods: applicable``: a space's overrides for some of its applicable algorithms."""
        if not isinstance(value, Mapping) or not value:
            raise self.error(where, "the suite's methods are 'applicable' (every algorithm that accepts the space), "
                                    "so a space gives only overrides for some of them: a mapping of algorithm to "
                                    f"overrides, e.g. {{coopt: [algorithm.total_steps=48]}}; got {value!r}.")
        return {str(self.component("algorithm", name, f"{where}.{name}")): self.overrides(extra, f"{where}.{name}")
                for name, extra in value.items()}

    def spaces_of(self, value: Any) -> dict[Any, Any]:
        """The ``spaces`` mapping, with ``all`` (alone, or as a key beside explicit entries) expanded to
        every registered space that no explicit entry names."""
        if value == ALL_SPACES:
            value = {ALL_SPACES: None}
        if not isinstance(value, Mapping) or not value:
            raise self.error("spaces", f"expected a mapping of space entries, or '{ALL_SPACES}'; got {value!r}.")
        if ALL_SPACES not in value:
            return dict(value)
        named = {entry.get("space", key) if isinstance(entry, Mapping) else key
                 for key, entry in value.items() if key != ALL_SPACES}
        out: dict[Any, Any] = {}
        for key, entry in value.items():
            if key == ALL_SPACES:
                out.update({name: entry for name in self.registry.names("space") if name not in named})
            else:
                out[key] = entry
        return out

    def suite(self, data: Any) -> Suite:
        if data is None:
            raise self.error("the top level", "the file is empty; a suite needs 'methods' and 'spaces' "
                                              "(docs/bench.md).")
        top = self.mapping(data, "the top level", SUITE_KEYS)
        for key in ("methods", "spaces"):
            if key not in top:
                raise self.error("the top level", f"no '{key}' (docs/bench.md shows the format).")
        description = top.get("description", "")
        if not isinstance(description, str):
            raise self.error("description", f"expected text; got {description!r}.")
        suite_keys = {"budget": self.component("budget", top.get("budget", "default"), "budget"),
                      "evaluation": self.evaluation(top.get("evaluation"), "evaluation"),
                      "columns": self.columns(top.get("columns"), "columns")}
        methods: dict[str, Method] | None = None
        if top["methods"] != APPLICABLE:
            if not isinstance(top["methods"], Mapping) or not top["methods"]:
                raise self.error("methods", f"expected a mapping of method names to methods, or '{APPLICABLE}'; got "
                                            f"{top['methods']!r}.")
            methods = {self.name(n, f"methods.{n}"): self.method(str(n), v) for n, v in top["methods"].items()}
        spaces = {self.name(k, f"spaces.{k}"): self.space(str(k), v, suite_keys, methods)
                  for k, v in self.spaces_of(top["spaces"]).items()}
        equal = top.get("equal_budget", True)
        if not isinstance(equal, bool):
            raise self.error("equal_budget", f"expected true or false; got {equal!r}.")
        suite = Suite(name=self.path.stem, path=self.path, description=description,
                      seeds=self.seeds(top.get("seeds", [0]), "seeds"),
                      overrides=self.overrides(top.get("overrides"), "overrides"), equal_budget=equal)
        if methods is None:
            methods = {}
            for entry in spaces.values():
                if self.checked is not None and not self.checked(entry.key):
                    continue
                applicable = applicable_algorithms(entry, suite.overrides, self.registry)
                extras = self.applicable_overrides.get(entry.key, {})
                refused = sorted(set(extras) - set(applicable))
                if refused:
                    raise self.error(f"spaces.{entry.key}.methods.{refused[0]}",
                                     f"algorithm '{refused[0]}' does not accept space '{entry.space}'; the ones "
                                     f"that do: {', '.join(applicable) or '(none)'}.")
                for algorithm in applicable:
                    methods.setdefault(algorithm, Method(name=algorithm, algorithm=algorithm))
                    entry.methods[algorithm] = extras.get(algorithm, ())
        suite.methods, suite.spaces = methods, spaces
        return suite


def applicable_algorithms(entry: SpaceEntry, overrides: tuple[str, ...], registry: Registry) -> list[str]:
    """The registered algorithms whose components accept ``entry``'s space: every check a run makes
    before its first iteration (the simulator's kinds, the components the algorithm requires, the
    distribution's kinds and the algorithm's own checks in ``setup``) passes.

    Spaces no installed simulator accepts get none.
    """
    from omegaconf import OmegaConf

    from coopt_core.config import compose_run_config
    from coopt_core.runner import build_context

    if not registry.compatible_simulators(entry.space) and entry.sim is None:
        return []
    out = []
    with tempfile.TemporaryDirectory(prefix="coopt_bench_check") as tmp:
        for algorithm in registry.names("algorithm"):
            try:
                cfg = compose_run_config([*entry.run_overrides(), *overrides, f"+algorithm={algorithm}"], registry)
                OmegaConf.resolve(cfg)
                ctx = build_context(cfg, Path(tmp), registry)
                registry.create_from_config("algorithm", cfg.algorithm).setup(ctx)
            except CooptError:
                continue
            out.append(algorithm)
    return out


__all__ = ["Evaluation", "Method", "SpaceEntry", "Suite", "applicable_algorithms", "named_suites", "load_suite",
           "suite_path"]
