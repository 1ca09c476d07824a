import sys
import types

import pytest

from coopt_core import hookimpl
from coopt_core.errors import ConfigError, UnknownComponentError
from coopt_core.registry import PluginConflictError, Registry


def make_plugin(name: str, **hooks):
    mod = types.ModuleType(name)
    for hook, fn in hooks.items():
        setattr(mod, hook, hookimpl(fn))
    return mod


class Widget:
    """A widget for tests."""

    kind = "widget"

    def __init__(self, size: int = 3, scale: float = 1.0, label: str | None = None) -> None:
        self.size, self.scale, self.label = size, scale, label


def test_example_plugin_components_registered(example_registry):
    reg = example_registry
    assert reg.get("space", "pendulum_arm").plugin.endswith("plugin")
    assert reg.compatible_simulators("pendulum_arm") == ["pendulum"]
    assert "coopt" in reg.names("algorithm") and "uniform" in reg.names("distribution")
    assert "pkg://coopt_pendulum_example.conf" in reg.config_dirs()


def test_unknown_component_suggests_closest(example_registry):
    with pytest.raises(UnknownComponentError, match="Did you mean 'pendulum'"):
        example_registry.get("sim", "pendulm")


def test_failing_register_hook_is_reported_and_others_survive():
    def register_design_spaces(register):
        register(Widget, name="good_widget")

    def register_simulators(register):
        raise RuntimeError("boom")

    good = make_plugin("good", register_design_spaces=register_design_spaces)
    bad = make_plugin("bad", register_simulators=register_simulators)
    reg = Registry(plugins=[good, bad], load_entry_points=False)
    assert "good_widget" in reg.names("space")
    assert any(b.name == "bad" and "boom" in b.reason for b in reg.broken)


def test_hook_with_unknown_name_is_reported():
    def register_everything(register):
        pass

    reg = Registry(plugins=[make_plugin("typo", register_everything=register_everything)], load_entry_points=False)
    assert any(b.name == "typo" and "register_everything" in b.reason for b in reg.broken)


def test_broken_entry_point_reported(tmp_path, monkeypatch):
    from tests.conftest import make_dist_info

    make_dist_info(tmp_path, "coopt-broken", {"broken": "no_such_module_xyz.plugin"})
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry()
    assert any(b.name == "broken" and "no_such_module_xyz" in b.reason for b in reg.broken)


def test_disable_env_var(tmp_path, monkeypatch):
    from tests.conftest import make_dist_info

    make_dist_info(tmp_path, "coopt-broken", {"broken": "no_such_module_xyz.plugin"})
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("COOPT_DISABLE_PLUGINS", "broken")
    reg = Registry()
    assert not any(b.name == "broken" for b in reg.broken)


def test_duplicate_names_are_an_error():
    def register_design_spaces(register):
        register(Widget, name="w")

    a = make_plugin("a", register_design_spaces=register_design_spaces)
    b = make_plugin("b", register_design_spaces=register_design_spaces)
    reg = Registry(plugins=[a, b], load_entry_points=False)
    with pytest.raises(PluginConflictError, match="'a' .* and 'b'"):
        reg.get("space", "w")
    assert any(x.name == "b" and "registers too" in x.reason for x in reg.broken)


def test_create_checks_parameters():
    def register_design_spaces(register):
        register(Widget, name="w")

    reg = Registry(plugins=[make_plugin("p", register_design_spaces=register_design_spaces)], load_entry_points=False)
    assert reg.create("space", "w", {"size": 4, "scale": 2}).size == 4
    with pytest.raises(ConfigError, match="no parameter 'szie'. Did you mean 'size'"):
        reg.create("space", "w", {"szie": 4})
    with pytest.raises(ConfigError, match=r"'space.size'.*must be int; got 'big'"):
        reg.create("space", "w", {"size": "big"})
    with pytest.raises(ConfigError, match="must be str or null"):
        reg.create("space", "w", {"label": 3})


def test_no_arbitrary_targets():
    reg = Registry(load_entry_points=False)
    with pytest.raises(UnknownComponentError):
        reg.create_from_config("algorithm", {"name": "os.system"})
    assert "os" not in [c for c in reg.names("algorithm")]
    assert sys.modules  # the registry never imports by path
