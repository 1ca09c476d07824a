"""Hydra glue: the plugins' config search path and the ``by_budget`` resolver.

Config groups come from plugin packages through one ``SearchPathPlugin`` of ours, registered in
our own process only (no global ``hydra_plugins`` namespace scan). Components whose parameters are a
dataclass get it as a config node ``schema/GROUP/NAME`` in Hydra's ``ConfigStore``, which their YAML extends.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hydra.core.config_search_path import ConfigSearchPath
from hydra.core.plugins import Plugins
from hydra.plugins.search_path_plugin import SearchPathPlugin
from omegaconf import DictConfig, OmegaConf

from coopt_core.errors import ConfigError

if TYPE_CHECKING:
    from coopt_core.registry import Registry

_CONFIG_DIRS: list[str] = []


class CooptSearchPathPlugin(SearchPathPlugin):
    """Appends every plugin's ``pkg://<package>.conf`` to Hydra's search path."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        for path in _CONFIG_DIRS:
            search_path.append(provider="coopt-plugin", path=path)


def install(registry: Registry) -> None:
    """Put the plugins' config directories on Hydra's search path, store the components' config
    schemas (:meth:`~coopt_core.registry.Registry.config_schemas`) and register the resolvers (idempotent)."""
    from hydra.core.config_store import ConfigStore

    _CONFIG_DIRS[:] = registry.config_dirs()
    store = ConfigStore.instance()
    for group, name, node in registry.config_schemas():
        store.store(group=group, name=name, node=node, provider="coopt")
    plugins = Plugins.instance()
    registered = {cls.__name__ for cls in plugins.discover(SearchPathPlugin)}
    if CooptSearchPathPlugin.__name__ not in registered:
        plugins.register(CooptSearchPathPlugin)
    register_resolvers()


def by_budget(options: Any, *, _root_: DictConfig) -> Any:
    """Resolver ``${by_budget:{smoke: 1, default: 10, paper: 100}}``: the value for the run's budget."""
    budget = OmegaConf.select(_root_, "budget.name", default="default")
    if budget in options:
        return options[budget]
    if "default" in options:
        return options["default"]
    raise ConfigError(f"No value for budget '{budget}' in {dict(options)}; give one for each of {list(options)}.")


def register_resolvers() -> None:
    """Register coopt's OmegaConf resolvers (idempotent)."""
    if not OmegaConf.has_resolver("by_budget"):
        OmegaConf.register_new_resolver("by_budget", by_budget)
