"""The plugin registry: loads entry points, collects components, builds them from configs.

Modelled on pluggy's host examples and simonw/llm: the core defines hooks; every plugin -- the
built-in ones under ``plugins/`` exactly like third-party packages -- implements ``register_*`` hooks.
A plugin that fails to import or whose hooks are malformed is reported by name and skipped; the
others keep working, and a run warns about it when it starts (:meth:`Registry.warn_broken`).
``COOPT_DISABLE_PLUGINS=a,b`` skips chosen plugins.

Two plugins registering the same component name: coopt does not guess which one is meant. The plugin
loaded first keeps its other components; the later one is unregistered completely (its hooks, its
components and its config directories) and reported as not loaded; and any use of the shared name
(``coopt run``, ``coopt info``, :meth:`Registry.create`) is a :class:`PluginConflictError` naming
both packages and how to choose one.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import inspect
import os
import sys
import types
import typing
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import pluggy
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from coopt_core import hookspecs
from coopt_core.errors import ConfigError, CooptError, did_you_mean, shown, unknown_name

DISABLE_ENV = "COOPT_DISABLE_PLUGINS"


@dataclass
class Component:
    """A registered component.

    Attributes:
        type: The component type (``space``, ``sim``, ...), also its config group.
        name: Its registered name, also its config option.
        factory: The class or function that builds it from keyword parameters.
        plugin: The name of the plugin that registered it.
        description: One line for ``coopt list``.
        defaults: Components a run uses with it when the command line names none (spaces, simulators),
            as ``{group: name}``, and settings of those default components as ``{"group.key": value}``
            (e.g. a PPO setting tuned for a robot family).
    """

    type: str
    name: str
    factory: Callable[..., Any]
    plugin: str
    description: str = ""
    defaults: dict[str, str] = field(default_factory=dict)

    @property
    def kind(self) -> str | None:
        """The design kind a space produces (a class attribute, read without building the space)."""
        return getattr(self.factory, "kind", None) or None

    @property
    def accepts(self) -> tuple[str, ...]:
        """The design kinds a simulator or distribution accepts."""
        return tuple(getattr(self.factory, "accepts", ()) or ())

    def takes(self, parameter: str) -> bool:
        """Whether the factory declares ``parameter``: a named argument, or a field of its ``config_class``."""
        config_class = getattr(self.factory, "config_class", None)
        if isinstance(config_class, type) and dataclasses.is_dataclass(config_class):
            if parameter in {f.name for f in dataclasses.fields(config_class)}:
                return True
        try:
            target = self.factory.__init__ if inspect.isclass(self.factory) else self.factory
            return parameter in inspect.signature(target).parameters
        except (TypeError, ValueError):
            return False


@dataclass
class BrokenPlugin:
    """A plugin that could not be loaded, and why."""

    name: str
    reason: str


@dataclass
class Conflict:
    """A component name registered by two plugins.

    Attributes:
        type: The component type.
        name: The shared name.
        plugins: The plugins registering it, in load order: the first keeps its other components, the
            later ones are unregistered completely.
    """

    type: str
    name: str
    plugins: list[str]


class PluginConflictError(CooptError):
    """A component name that two installed plugins register; using it is refused until one is removed."""


class Registry:
    """All components contributed by the installed plugins.

    Args:
        plugins: Extra plugin objects or modules to register (tests, embedding); by default only the
            ``coopt`` entry points are loaded.
        load_entry_points: Whether to load the installed entry points.
    """

    def __init__(self, plugins: Iterable[Any] = (), load_entry_points: bool = True) -> None:
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        self.components: dict[str, dict[str, Component]] = {t: {} for t in hookspecs.all_component_hooks()}
        self.retired: dict[str, dict[str, str]] = {t: {} for t in hookspecs.all_component_hooks()}
        self.broken: list[BrokenPlugin] = []
        self.conflicts: dict[str, dict[str, Conflict]] = {t: {} for t in hookspecs.all_component_hooks()}
        self.packages: dict[str, str] = {}
        """The distribution (package) of each entry-point plugin, by plugin name."""
        self.disabled = {p.strip() for p in os.environ.get(DISABLE_ENV, "").split(",") if p.strip()}
        self._warned = False
        self._retired_by: dict[tuple[str, str], str] = {}
        self._builtin_plugins()
        if load_entry_points:
            self._load_entry_points()
        for plugin in plugins:
            self._register_plugin(plugin, getattr(plugin, "__name__", repr(plugin)))
        self._collect()
        self._drop_conflicting()

    # -- loading ----------------------------------------------------------------------------
    def _builtin_plugins(self) -> None:
        from coopt_core import builtin_plugin

        self._register_plugin(builtin_plugin, "core")
        self.packages["core"] = "coopt-core"

    def _load_entry_points(self) -> None:
        for ep in sorted(importlib.metadata.entry_points(group=hookspecs.PROJECT), key=lambda e: e.name):
            dist = getattr(ep, "dist", None)
            if dist is not None and ep.name not in self.packages:
                self.packages[ep.name] = dist.name
            if ep.name in self.disabled:
                self.pm.set_blocked(ep.name)
                continue
            if self.pm.get_plugin(ep.name) is not None or self.pm.is_blocked(ep.name):
                continue
            try:
                plugin = ep.load()
            except Exception as exc:  # a broken plugin must not break the others
                self.broken.append(BrokenPlugin(ep.name, f"import failed: {type(exc).__name__}: {exc}"))
                continue
            self._register_plugin(plugin, ep.name)

    def _register_plugin(self, plugin: Any, name: str) -> None:
        if name in self.disabled:
            return
        try:
            self.pm.register(plugin, name=name)
            self.pm.check_pending()
        except Exception as exc:
            if self.pm.is_registered(plugin):
                self.pm.unregister(plugin)
            self.broken.append(BrokenPlugin(name, f"bad hook: {exc}"))

    def _collect(self) -> None:
        for ctype, hook_name in hookspecs.all_component_hooks().items():
            for impl in getattr(self.pm.hook, hook_name).get_hookimpls():
                self._call_impl(impl, ctype)

    def _call_impl(self, impl: pluggy.HookImpl, ctype: str) -> None:
        plugin = impl.plugin_name

        def register(
            factory: Callable[..., Any] | None = None,
            name: str | None = None,
            description: str = "",
            defaults: Mapping[str, str] | None = None,
            retired: str | None = None,
        ) -> None:
            if retired is not None:  # a former component: naming it says what replaced it
                if not name:
                    raise ValueError("register(retired=...) needs a name")
                self.retired[ctype][name] = retired
                self._retired_by[(ctype, name)] = plugin
                return
            if factory is None:
                raise ValueError("register() needs a factory")
            cname = name or getattr(factory, "name", "") or getattr(factory, "__name__", "")
            if not cname:
                raise ValueError("register() needs a name")
            known = self.components[ctype].get(cname)
            clash = self.conflicts[ctype].get(cname)
            if known is not None and known.plugin == plugin:
                raise ValueError(f"{hookspecs.COMPONENT_LABELS[ctype]} '{cname}' is registered twice")
            if clash is not None:  # a third plugin with the same name
                clash.plugins.append(plugin)
                return
            if known is not None:
                self.conflicts[ctype][cname] = Conflict(ctype, cname, [known.plugin, plugin])
                return
            desc = description or (inspect.getdoc(factory) or "").split("\n")[0]
            self.components[ctype][cname] = Component(ctype, cname, factory, plugin, desc, dict(defaults or {}))

        before = {t: dict(c) for t, c in self.components.items()}
        retired_before = {t: dict(c) for t, c in self.retired.items()}
        conflicts_before = {t: {n: dataclasses.replace(c, plugins=list(c.plugins)) for n, c in table.items()}
                            for t, table in self.conflicts.items()}
        try:
            impl.function(register=register)
        except Exception as exc:
            self.components, self.retired, self.conflicts = before, retired_before, conflicts_before
            self.broken.append(BrokenPlugin(plugin, f"{impl.function.__name__} failed: {type(exc).__name__}: {exc}"))

    def _drop_conflicting(self) -> None:
        """Unregister every plugin that registered a name an earlier plugin had registered."""
        losers: dict[str, Conflict] = {}
        for clashes in self.conflicts.values():
            for conflict in clashes.values():
                for plugin in conflict.plugins[1:]:
                    losers.setdefault(plugin, conflict)
        for plugin, conflict in losers.items():
            for table in self.components.values():
                for cname in [n for n, c in table.items() if c.plugin == plugin]:
                    del table[cname]
            for (ctype, cname), owner in self._retired_by.items():
                if owner == plugin:
                    self.retired[ctype].pop(cname, None)
            if self.pm.get_plugin(plugin) is not None:
                self.pm.unregister(name=plugin)
            label = hookspecs.COMPONENT_LABELS[conflict.type]
            first = conflict.plugins[0]
            self.broken.append(BrokenPlugin(plugin, (
                f"conflict: it registers the {label} '{conflict.name}', which plugin '{first}' "
                f"(package {self.package_of(first)}) registers too")))

    def package_of(self, plugin: str) -> str:
        """The distribution a plugin comes from (its plugin name for one registered directly)."""
        return self.packages.get(plugin, plugin)

    def conflict_error(self, conflict: Conflict) -> PluginConflictError:
        """The error for using a name that several plugins register, naming their packages."""
        label = hookspecs.COMPONENT_LABELS[conflict.type]
        plugins = conflict.plugins
        named = ", ".join(f"'{self.package_of(p)}' (plugin '{p}')" for p in plugins[:-1])
        named += f" and '{self.package_of(plugins[-1])}' (plugin '{plugins[-1]}')"
        later = ", ".join(f"'{p}'" for p in plugins[1:])
        choose = "; ".join(f"{DISABLE_ENV}={','.join(q for q in plugins if q != p)} keeps '{p}'" for p in plugins)
        two = len(plugins) == 2
        return PluginConflictError(
            f"The {label} '{conflict.name}' is registered by {'two' if two else len(plugins)} installed packages, "
            f"{named}, so coopt does not guess which one you mean, and {later} {'is' if two else 'are'} not "
            f"loaded at all. {'Uninstall one of them' if two else 'Uninstall all but one of them'}, or choose "
            f"one by disabling the {'other' if two else 'others'}: {choose}."
        )

    def broken_warning(self) -> str | None:
        """The warning a run prints when it starts while installed plugins failed to load, or None."""
        if not self.broken:
            return None
        listing = "; ".join(f"'{b.name}' ({b.reason})" for b in self.broken)
        names = ",".join(sorted(self.disabled | {b.name for b in self.broken}))
        many = len(self.broken) > 1
        return (
            f"coopt: warning: {'these plugins were' if many else 'a plugin was'} not loaded and "
            f"{'their' if many else 'its'} components are unavailable: {listing}. 'coopt list' shows every "
            f"plugin; fix or uninstall {'them' if many else 'it'}, or set {DISABLE_ENV}={names} to skip "
            f"{'them' if many else 'it'} without this warning."
        )

    def warn_broken(self) -> None:
        """Print :meth:`broken_warning` to stderr, once per registry."""
        text = self.broken_warning()
        if text and not self._warned:
            print(text, file=sys.stderr)
            self._warned = True

    # -- queries ----------------------------------------------------------------------------
    def get(self, ctype: str, name: str) -> Component:
        """Look up a component by type and name, with a "Did you mean" error.

        Raises:
            UnknownComponentError: For a name no plugin registers.
            PluginConflictError: For a name two plugins register.
        """
        if ctype not in self.components:
            raise unknown_name("component type", ctype, self.components)
        if name in self.conflicts[ctype]:
            raise self.conflict_error(self.conflicts[ctype][name])
        table = self.components[ctype]
        if name not in table and name in self.retired[ctype]:
            raise ConfigError(
                f"The {hookspecs.COMPONENT_LABELS[ctype]} '{name}' no longer exists: {self.retired[ctype][name]}"
            )
        if name not in table:
            hint = ""
            broken = [b.name for b in self.broken]
            if broken:
                hint = f"Plugins that failed to load: {', '.join(broken)} (see 'coopt list')."
            raise unknown_name(hookspecs.COMPONENT_LABELS[ctype], name, table, hint)
        return table[name]

    def names(self, ctype: str) -> list[str]:
        """Registered names of one component type."""
        return sorted(self.components[ctype])

    def config_dirs(self) -> list[str]:
        """Hydra search-path entries contributed by plugins, in the order the plugins were loaded (the
        order in which their component names win, so that a name's YAML comes from its own plugin)."""
        dirs: list[str] = []
        for impl in self.pm.hook.register_config_dirs.get_hookimpls():
            result = typing.cast("Iterable[str]", impl.function() or [])
            dirs.extend(str(d) for d in result)
        return dirs

    def config_schemas(self) -> list[tuple[str, str, dict[str, Any]]]:
        """``("schema/" + group, name, defaults)`` of every component with a dataclass ``config_class``.

        A component whose parameters are a dataclass (e.g. ``ppo``'s :class:`~coopt_rl.trainer.PPOTrainerConfig`)
        keeps its defaults there only; its YAML config extends this node (``defaults:
        [/schema/GROUP/NAME@_here_, _self_]``) and sets only what differs, e.g. values that depend on
        the budget. The nodes live outside the option groups, so sweeps over a group do not see them.
        """
        out = []
        for ctype, table in self.components.items():
            for name, comp in table.items():
                config_class = getattr(comp.factory, "config_class", None)
                if isinstance(config_class, type) and dataclasses.is_dataclass(config_class):
                    out.append((f"schema/{ctype}", name, {"name": name, **dataclasses.asdict(config_class())}))
        return out

    def compatible_simulators(self, space_name: str) -> list[str]:
        """Names of the simulators that accept the designs of space ``space_name``."""
        kind = self.get("space", space_name).kind
        return sorted(n for n, c in self.components["sim"].items() if kind in c.accepts)

    # -- building ---------------------------------------------------------------------------
    def create(self, ctype: str, name: str, params: Mapping[str, Any] | None = None, *,
               inherit: Mapping[str, Any] | None = None, **extra: Any) -> Any:
        """Build a registered component, checking its parameters against the factory's signature.

        Args:
            ctype: Component type.
            name: Registered name.
            params: Parameters from the config (checked: unknown names and wrong types are errors).
            inherit: Run-level values of parameters that a component may declare (``{"device": "cuda"}``):
                passed where the factory takes the parameter (:meth:`Component.takes`) and ``params``
                leaves it out or null.
            **extra: Arguments supplied by the framework (e.g. ``space=``), not checked.

        Raises:
            ConfigError: For an unknown parameter or a value of the wrong type.
        """
        comp = self.get(ctype, name)
        params = dict(params or {})
        for key, value in (inherit or {}).items():
            if params.get(key) is None and key not in extra and comp.takes(key):
                params[key] = value
        check_parameters(comp, params, extra)
        try:
            obj = comp.factory(**extra, **params)
        except CooptError:
            raise
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                f"Cannot build {hookspecs.COMPONENT_LABELS[ctype]} '{name}' with parameters {params}: {exc}"
            ) from None
        try:
            obj.name = name
        except AttributeError:
            pass
        return obj

    def create_from_config(self, ctype: str, node: Any, *, inherit: Mapping[str, Any] | None = None,
                           **extra: Any) -> Any:
        """Build the component described by a config node ``{name: ..., <params>}`` (``inherit``: as :meth:`create`)."""
        if isinstance(node, str):
            return self.create(ctype, node, {}, inherit=inherit, **extra)
        if isinstance(node, DictConfig):
            try:
                data = OmegaConf.to_container(node, resolve=True)
            except OmegaConfBaseException as exc:  # an interpolation that does not resolve, a missing value
                key = getattr(exc, "full_key", None) or ctype
                reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise ConfigError(
                    f"The setting '{key}' of the {hookspecs.COMPONENT_LABELS.get(ctype, ctype)} config has no "
                    f"usable value: {reason}. Give it a value (e.g. {key}=...) or refer to a key that exists."
                ) from None
        else:
            data = dict(node)
        assert isinstance(data, dict)
        name = data.pop("name", None)
        if not name:
            raise ConfigError(f"The '{ctype}' config has no 'name' key: {data}.")
        _refuse_instantiation_keys(ctype, data)
        params = {str(k): v for k, v in data.items() if not str(k).startswith("_")}
        return self.create(ctype, str(name), params, inherit=inherit, **extra)


#: Keys with which ``hydra.utils.instantiate`` would build an arbitrary object.
INSTANTIATION_KEYS = ("_target_", "_partial_", "_args_", "_recursive_", "_convert_")


def _refuse_instantiation_keys(ctype: str, data: Any, path: str = "") -> None:
    """Refuse Hydra's instantiation keys anywhere in a component config: coopt builds only registered
    components, by name, so such a key would be ignored at best and is refused instead."""
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for key, value in items:
        where = f"{path}.{key}" if path else f"{ctype}.{key}"
        if str(key) in INSTANTIATION_KEYS:
            raise ConfigError(
                f"The setting '{where}' is not allowed: coopt builds only registered components, chosen by name "
                f"('{ctype}.name' or '+{ctype}=NAME'), and never instantiates a '{key}' from a config. Remove it; to "
                f"use your own class, register it as a component in a plugin (see docs/plugins.md)."
            )
        _refuse_instantiation_keys(ctype, value, where)


def check_fields(config_class: type, params: Mapping[str, Any], label: str,
                 retired: Mapping[str, str] | None = None) -> None:
    """Reject parameters that are not fields of the dataclass ``config_class``, or of the wrong type.

    Args:
        config_class: A dataclass whose fields are the component's parameters.
        params: The parameters given.
        label: The component, for messages (e.g. ``"trainer 'ppo'"``).
        retired: Former parameters and what replaced them, for a message that says so.

    Raises:
        ConfigError: Naming the parameter and the valid ones.
    """
    valid = [f.name for f in dataclasses.fields(config_class)]
    hints = typing.get_type_hints(config_class)
    for key, value in params.items():
        if retired and key in retired:
            raise ConfigError(f"{label.capitalize()} no longer takes '{key}': {retired[key]}.")
        if key not in valid:
            raise ConfigError(
                f"{label.capitalize()} has no parameter '{key}'.{did_you_mean(key, valid)} "
                f"Its parameters: {', '.join(valid)}."
            )
        if not _value_fits(value, hints[key]):
            raise ConfigError(f"Parameter '{key}' of {label} must be {_type_name(hints[key])}; got {shown(value)} "
                              f"({type(value).__name__}).")


def check_parameters(comp: Component, params: Mapping[str, Any], extra: Mapping[str, Any]) -> None:
    """Reject parameters a factory does not take, and values whose type contradicts its annotations.

    A factory that takes ``**params`` checks them itself (e.g. with :func:`check_fields`).
    """
    try:
        target = comp.factory.__init__ if inspect.isclass(comp.factory) else comp.factory
        sig = inspect.signature(target)
        hints = typing.get_type_hints(target)
    except (TypeError, ValueError, NameError):
        return
    accepts_kwargs = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    valid = [p for p in sig.parameters if p not in ("self", *extra)]
    for key, value in params.items():
        if key not in sig.parameters:
            if accepts_kwargs:
                continue
            raise ConfigError(
                f"{hookspecs.COMPONENT_LABELS[comp.type].capitalize()} '{comp.name}' has no parameter "
                f"'{key}'.{did_you_mean(key, valid)} Its parameters: {', '.join(valid) or '(none)'}."
            )
        if key in hints and not _value_fits(value, hints[key]):
            raise ConfigError(
                f"Parameter '{comp.type}.{key}' of {hookspecs.COMPONENT_LABELS[comp.type]} '{comp.name}' "
                f"must be {_type_name(hints[key])}; got {shown(value)} ({type(value).__name__})."
            )


def _value_fits(value: Any, hint: Any) -> bool:
    origin = typing.get_origin(hint)
    if hint is Any:
        return True
    if origin in (typing.Union, types.UnionType):
        return any(_value_fits(value, h) for h in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is bool:
        return isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin in (list, tuple, typing.Sequence, Sequence) or hint in (list, tuple):
        return isinstance(value, (list, tuple, ListConfig))
    if origin in (dict, typing.Mapping, Mapping) or hint is dict:
        return isinstance(value, (dict, DictConfig))
    return True


def _type_name(hint: Any) -> str:
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " or ".join(_type_name(h) for h in typing.get_args(hint))
    if hint is type(None):
        return "null"
    return getattr(hint, "__name__", str(hint))


_REGISTRY: Registry | None = None


def get_registry(refresh: bool = False) -> Registry:
    """The process-wide registry of installed plugins (built on first use)."""
    global _REGISTRY
    if _REGISTRY is None or refresh:
        _REGISTRY = Registry()
    return _REGISTRY
