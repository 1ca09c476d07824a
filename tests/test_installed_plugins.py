"""Every installed plugin loads, and every component it registers has a config that composes."""

import pytest

from coopt_core.config import compose_component
from coopt_core.hookspecs import component_hooks
from coopt_core.registry import Registry

REGISTRY = Registry()
COMPONENTS = [(t, n) for t in component_hooks() for n in REGISTRY.names(t)]


def test_no_installed_plugin_is_broken():
    assert not REGISTRY.broken, "\n".join(f"{b.name}: {b.reason}" for b in REGISTRY.broken)


@pytest.mark.parametrize("ctype, name", COMPONENTS, ids=[f"{t}/{n}" for t, n in COMPONENTS])
def test_component_config_composes(ctype, name):
    node = compose_component(REGISTRY, ctype, name)
    assert node.name == name, f"{ctype}/{name}.yaml must say 'name: {name}'"
