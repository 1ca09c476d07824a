"""Installed plugins that clash or fail to import: named, never silently chosen or ignored."""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from pathlib import Path

import pytest

from coopt_core import cli as coopt_cli
from coopt_core import registry as registry_module
from coopt_core.registry import PluginConflictError, Registry
from tests.conftest import make_dist_info

SMOKE = ["+space=pendulum_arm", "budget=smoke", "progress=false", "hydra.run.dir=out"]

PLUGIN = textwrap.dedent("""
    from coopt_core import hookimpl
    from coopt_pendulum_example.space import PendulumArmSpace

    class Twin(PendulumArmSpace):
        '''The twin space of {pkg}.'''

    class Own(PendulumArmSpace):
        '''A space only {pkg} has.'''

    @hookimpl
    def register_design_spaces(register):
        register(Twin, name="twin")
        register(Own, name="only_{pkg}")

    @hookimpl
    def register_config_dirs():
        return ["pkg://{pkg}.conf"]
""")


def make_plugin_package(site: Path, pkg: str, max_length: float) -> None:
    """An installed package ``coopt-<pkg>`` whose plugin registers ``twin`` and ``only_<pkg>``."""
    root = site / pkg
    for sub in ("", "conf", "conf/space"):
        (root / sub).mkdir(parents=True, exist_ok=True)
        (root / sub / "__init__.py").write_text("")
    (root / "plugin.py").write_text(PLUGIN.format(pkg=pkg))
    for name in ("twin", f"only_{pkg}"):
        (root / "conf" / "space" / f"{name}.yaml").write_text(f"name: {name}\nmax_length: {max_length}\n")
    make_dist_info(site, f"coopt-{pkg}", {pkg: f"{pkg}.plugin"})


@pytest.fixture
def clashing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, example_registry) -> Path:
    """Two installed packages, coopt-clash_a and coopt-clash_b, both registering the space ``twin``."""
    site = tmp_path / "site"
    make_plugin_package(site, "clash_a", 1.1)
    make_plugin_package(site, "clash_b", 1.9)
    make_dist_info(site, "coopt-pendulum-example-dev", {"pendulum_example": "coopt_pendulum_example.plugin"})
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delenv("COOPT_DISABLE_PLUGINS", raising=False)
    return site


@pytest.fixture
def coopt(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys) -> Callable[..., tuple[int, str, str]]:
    """``coopt ARGS`` in this process with a fresh registry of the installed plugins."""
    monkeypatch.chdir(tmp_path)

    def run(*args: str) -> tuple[int, str, str]:
        monkeypatch.setattr(registry_module, "_REGISTRY", Registry())
        code = coopt_cli.main(list(args))
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run


def test_a_name_two_packages_register_is_an_error_naming_both(clashing: Path) -> None:
    reg = Registry()
    with pytest.raises(PluginConflictError) as info:
        reg.get("space", "twin")
    msg = str(info.value)
    for fragment in ("'twin'", "'coopt-clash_a'", "'coopt-clash_b'", "COOPT_DISABLE_PLUGINS=clash_b keeps 'clash_a'",
                     "COOPT_DISABLE_PLUGINS=clash_a keeps 'clash_b'"):
        assert fragment in msg, (fragment, msg)
    with pytest.raises(PluginConflictError):
        reg.create("space", "twin")


def test_the_later_plugin_is_unregistered_completely(clashing: Path) -> None:
    reg = Registry()
    assert "only_clash_a" in reg.names("space") and "only_clash_b" not in reg.names("space")
    assert reg.pm.get_plugin("clash_b") is None
    assert "pkg://clash_a.conf" in reg.config_dirs() and "pkg://clash_b.conf" not in reg.config_dirs()
    (broken,) = [b for b in reg.broken if b.name == "clash_b"]
    assert "'twin'" in broken.reason and "coopt-clash_a" in broken.reason


def test_config_dirs_follow_the_load_order(example_registry) -> None:
    import types

    from coopt_core import hookimpl

    def plugin(name: str) -> types.ModuleType:
        mod = types.ModuleType(name)
        mod.register_config_dirs = hookimpl(lambda: [f"pkg://{name}.conf"])  # type: ignore[attr-defined]
        return mod

    reg = Registry(plugins=[plugin("first"), plugin("second")], load_entry_points=False)
    assert reg.config_dirs() == ["pkg://first.conf", "pkg://second.conf"]


def test_info_and_run_refuse_the_shared_name(clashing: Path, coopt) -> None:
    code, out, err = coopt("info", "space", "twin")
    assert code == 2 and "Traceback" not in err
    assert "coopt-clash_a" in err and "coopt-clash_b" in err
    code, out, err = coopt("run", "+space=twin", "budget=smoke")
    assert code == 2 and "coopt-clash_a" in err and "coopt-clash_b" in err
    code, out, err = coopt("list")
    assert code == 0 and "clash_b" in out and "'twin'" in out


def test_disabling_one_package_chooses_the_other(clashing: Path, coopt, monkeypatch: pytest.MonkeyPatch) -> None:
    for disabled, kept, length in (("clash_b", "clash_a", "1.1"), ("clash_a", "clash_b", "1.9")):
        monkeypatch.setenv("COOPT_DISABLE_PLUGINS", disabled)
        code, out, err = coopt("info", "space", "twin")
        assert code == 0, err
        assert f"from plugin '{kept}'" in out and f"max_length: {length}" in out, out


# -- a plugin that fails to import ---------------------------------------------------------------
@pytest.fixture
def broken_installed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, example_registry) -> Path:
    site = tmp_path / "site"
    make_dist_info(site, "coopt-broken-thing", {"broken_thing": "no_such_module_xyz.plugin"})
    make_dist_info(site, "coopt-pendulum-example-dev", {"pendulum_example": "coopt_pendulum_example.plugin"})
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delenv("COOPT_DISABLE_PLUGINS", raising=False)
    return site


def test_run_warns_once_about_a_plugin_that_failed_to_import(broken_installed: Path, coopt, monkeypatch) -> None:
    code, out, err = coopt("run", *SMOKE)
    assert code == 0, err
    assert err.count("a plugin was not loaded") == 1 and err.count("'broken_thing'") == 1, err
    assert "no_such_module_xyz" in err and "COOPT_DISABLE_PLUGINS=broken_thing" in err
    monkeypatch.setenv("COOPT_DISABLE_PLUGINS", "broken_thing")
    code, out, err = coopt("run", *SMOKE, "hydra.run.dir=out2")
    assert code == 0, err
    assert "broken_thing" not in err and "not loaded" not in err


def test_resume_warns_about_a_plugin_that_failed_to_import(broken_installed: Path, coopt, monkeypatch) -> None:
    monkeypatch.setenv("COOPT_DISABLE_PLUGINS", "broken_thing")
    code, out, err = coopt("run", *SMOKE, "hydra.run.dir=first")
    assert code == 0, err
    monkeypatch.delenv("COOPT_DISABLE_PLUGINS")
    code, out, err = coopt("resume", "first")
    assert err.count("a plugin was not loaded") == 1 and "'broken_thing'" in err, err


def test_broken_warning_is_none_when_every_plugin_loaded(example_registry) -> None:
    assert example_registry.broken_warning() is None
