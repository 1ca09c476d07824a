"""Composing configs outside the CLI (tests, notebooks) with the plugins' search path."""

from __future__ import annotations

from collections.abc import Sequence

from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig

from coopt_core import hydra_support
from coopt_core.registry import Registry, get_registry


def compose_run_config(overrides: Sequence[str], registry: Registry | None = None) -> DictConfig:
    """Compose a run config as ``coopt run`` would (defaults filled in), without running it.

    Args:
        overrides: Command-line overrides, e.g. ``["+space=pendulum_arm", "budget=smoke"]``.
        registry: The plugin registry.
    """
    from coopt_core.resolution import resolve_components

    registry = registry or get_registry()
    hydra_support.install(registry)
    return compose_resolved(resolve_components(list(overrides), registry))


def compose_resolved(overrides: Sequence[str]) -> DictConfig:
    """Compose a run config from overrides whose components are already resolved (search path installed)."""
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="coopt_conf", version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def compose_component(registry: Registry, ctype: str, name: str) -> DictConfig:
    """Compose one component's config node (``+<ctype>=<name>``) and resolve it at the default budget."""
    from omegaconf import OmegaConf

    hydra_support.install(registry)
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="coopt_conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"+{ctype}={name}"])
    node = cfg[ctype]
    OmegaConf.resolve(cfg)
    return node
