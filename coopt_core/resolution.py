"""Resolving a command line's components before Hydra composes it.

:func:`resolve_components` validates the components an override list names (with "Did you mean
...?"), checks that the simulator accepts the space's designs, and adds the components and settings
that the space, the simulator and the trainer name as their defaults; :func:`check_setting_keys`
refuses a setting whose key the config lacks. ``coopt run`` and :func:`coopt_core.config.compose_run_config`
both start here.
"""

from __future__ import annotations

import re
from functools import lru_cache
from importlib.resources import files

from omegaconf import DictConfig, OmegaConf

from coopt_core.errors import ConfigError, CooptError, IncompatibleComponentsError, unknown_name
from coopt_core.hookspecs import COMPONENT_LABELS
from coopt_core.registry import Registry

GROUP_ORDER = ("space", "sim", "task", "algorithm", "trainer", "distribution", "controller")
OVERRIDE = re.compile(r"^(\+\+|\+|~)?([A-Za-z_][A-Za-z0-9_]*)=(.*)$")
SETTING = re.compile(r"^(\+\+|\+|~)?([A-Za-z_][\w.]*)=")  # any key, dotted too


@lru_cache(maxsize=1)
def default_experiment() -> DictConfig:
    """``conf/default_experiment.yaml``: what ``coopt run`` runs when no design space is named."""
    cfg = OmegaConf.create((files("coopt_conf") / "default_experiment.yaml").read_text())
    assert isinstance(cfg, DictConfig)
    return cfg


def _sweep_values(value: str) -> list[str] | None:
    """The option names in ``a`` or ``a,b``; None for other sweep syntax (left to Hydra)."""
    if re.fullmatch(r"[A-Za-z0-9_\-]+(,[A-Za-z0-9_\-]+)*", value):
        return value.split(",")
    return None


def resolve_components(overrides: list[str], registry: Registry) -> list[str]:
    """Validate component overrides and add the default components of the chosen space and simulator.

    Args:
        overrides: Hydra overrides as typed by the user.
        registry: The plugin registry.

    Returns:
        The overrides to hand to Hydra.

    Plugins that failed to load are named in a warning on stderr (once per registry,
    :meth:`~coopt_core.registry.Registry.warn_broken`).

    Raises:
        UnknownComponentError: For a name no plugin registers.
        IncompatibleComponentsError: For a simulator that cannot simulate the space.
        PluginConflictError: For a name that two installed plugins register.
    """
    registry.warn_broken()
    chosen: dict[str, list[str]] = {}
    out: list[str] = []
    for o in overrides:
        m = OVERRIDE.match(o)
        if m and m.group(2) in (*GROUP_ORDER, "budget"):
            _check_group_value(o, m.group(1) or "", m.group(2), m.group(3), registry)
        if m and m.group(2) == "budget" and m.group(1) is None:
            budgets = budget_names()
            for b in _sweep_values(m.group(3)) or []:
                if b not in budgets:
                    raise unknown_name("budget", b, budgets)
        if m and m.group(2) in GROUP_ORDER and m.group(1) != "~":
            group, value = m.group(2), m.group(3)
            values = _sweep_values(value)
            if values is not None:
                for v in values:
                    registry.get(group, v) if v in registry.components[group] else _raise_unknown(registry, group, v)
                chosen[group] = values
            out.append(f"+{group}={value}" if m.group(1) in (None, "") else o)
        else:
            out.append(o)
    if "space" not in chosen:
        default = default_experiment()
        space_name = str(default.space)
        if space_name not in registry.components["space"]:
            raise CooptError(
                f"No design space given and the default experiment's space '{space_name}' is not installed. "
                f"{default.plugin_hint} Or name a space with '+space=NAME'; installed: "
                f"{', '.join(registry.names('space')) or '(none)'}."
            )
        out = [f"+space={space_name}", *[str(o) for o in default.overrides], *out]
        chosen["space"] = [space_name]
    spaces = [registry.get("space", s) for s in chosen["space"]]
    kinds = {s.kind for s in spaces}
    if len(kinds) > 1 and "sim" not in chosen:
        raise IncompatibleComponentsError(
            f"The spaces {chosen['space']} produce different kinds of design ({sorted(str(k) for k in kinds)}); "
            "sweep them in separate runs or name the simulator with '+sim=NAME'."
        )
    space = spaces[0]
    compatible = registry.compatible_simulators(space.name)
    if "sim" in chosen:
        for s in spaces:
            ok = registry.compatible_simulators(s.name)
            for sim in chosen["sim"]:
                if sim not in ok:
                    raise IncompatibleComponentsError(
                        f"Simulator '{sim}' cannot simulate design space '{s.name}' (it produces '{s.kind}' "
                        f"designs; '{sim}' accepts {list(registry.get('sim', sim).accepts)}). Simulators for "
                        f"'{s.name}': {', '.join(ok) or '(none installed)'}."
                    )
    else:
        preferred = space.defaults.get("sim")
        if preferred in compatible:
            pick = preferred
        elif len(compatible) == 1:
            pick = compatible[0]
        elif not compatible:
            raise IncompatibleComponentsError(
                f"No installed simulator accepts the '{space.kind}' designs of space '{space.name}'. Installed "
                f"simulators: {', '.join(registry.names('sim')) or '(none)'}; install a plugin that simulates "
                f"'{space.kind}' designs."
            )
        else:
            raise IncompatibleComponentsError(
                f"Several simulators accept the designs of space '{space.name}': {', '.join(compatible)}. "
                "Choose one with '+sim=NAME'."
            )
        out.append(f"+sim={pick}")
        chosen["sim"] = [pick]
    defaults: dict[str, str] = {}
    for comp in (registry.get("sim", chosen["sim"][0]), space):  # the space's choices win
        defaults.update(comp.defaults)
    trainer = (chosen.get("trainer") or [defaults.get("trainer", "")])[0]
    if trainer in registry.components["trainer"]:  # a trainer's own defaults (its controller) come last
        defaults = {**registry.get("trainer", trainer).defaults, **defaults}
    added = [group for group in GROUP_ORDER[2:]
             if group not in chosen and group in defaults and defaults[group] in registry.components[group]]
    out += [f"+{group}={defaults[group]}" for group in added]
    out += _default_settings(defaults, added, overrides)
    present = {m.group(2) for m in map(OVERRIDE.match, out) if m and m.group(1) != "~"}
    if "algorithm" not in present:
        raise CooptError(
            f"Space '{space.name}' names no default algorithm; choose one with '+algorithm=NAME' from "
            f"{', '.join(registry.names('algorithm'))}."
        )
    algorithms = chosen.get("algorithm") or [next(
        m.group(3) for m in map(OVERRIDE.match, out) if m and m.group(2) == "algorithm")]
    for algo in algorithms:
        for group in getattr(registry.get("algorithm", algo).factory, "requires", ()):
            if group not in present:
                wanted = defaults.get(group)
                why = (f"the default '{wanted}' named by space '{space.name}' is not installed" if wanted
                       else f"space '{space.name}' names no default")
                raise CooptError(
                    f"Algorithm '{algo}' needs a {COMPONENT_LABELS[group]} and {why}. Choose one with "
                    f"'+{group}=NAME' from: {', '.join(registry.names(group)) or '(none installed)'}."
                )
    return out


def _default_settings(defaults: dict[str, str], added: list[str], overrides: list[str]) -> list[str]:
    """Settings (``group.key: value``) a space or simulator gives its default components.

    A setting applies only to a group whose component was added as the default (not chosen on the
    command line) and only if the command line does not set the same key.
    """
    typed = {m.group(2) for m in map(SETTING.match, overrides) if m}
    return [f"{key}={value}" for key, value in defaults.items()
            if key.split(".")[0] in added and "." in key and key not in typed]


def check_setting_keys(overrides: list[str]) -> None:
    """Refuse a setting whose key the run config lacks, with "Did you mean", before Hydra runs.

    Only plain ``group.key=value`` overrides are checked (``+`` appends a key on purpose; ``hydra.``
    keys are Hydra's). Anything that does not compose here (a sweep, a bad value) is left to Hydra.

    Raises:
        UnknownComponentError: For a key that is not in its config node, naming the node's keys.
    """
    from coopt_core.config import compose_resolved

    settings = [m.group(2) for m in map(SETTING.match, overrides)
                if m and m.group(1) is None and "." in m.group(2) and not m.group(2).startswith("hydra.")]
    if not settings:
        return
    try:
        cfg = compose_resolved([o for o in overrides if (m := SETTING.match(o)) is None or m.group(2) not in settings])
    except Exception:  # noqa: BLE001 - Hydra reports what does not compose
        return
    for key in settings:
        top = key.split(".")[0]
        if top not in cfg:
            groups = [str(k) for k in cfg.keys() if k != "hydra" and isinstance(cfg.get(k), DictConfig)]
            raise unknown_name("config group", top, groups,
                               hint=f"'{key}' sets a key of '{top}', which this run's config does not have; a "
                                    "component group that is not in the run is added with '+GROUP=NAME' (see "
                                    "'coopt list').")
        parent, _, leaf = key.rpartition(".")
        node = OmegaConf.select(cfg, parent)
        if isinstance(node, DictConfig) and leaf not in node:
            raise unknown_name(f"'{parent}' setting", leaf, [str(k) for k in node.keys()],
                               hint=f"To add a new key on purpose, write '+{key}=...'.")


def budget_names() -> list[str]:
    """The options of the ``budget`` group."""
    return sorted(p.name[:-5] for p in files("coopt_conf.budget").iterdir() if p.name.endswith(".yaml"))


def _check_group_value(override: str, prefix: str, group: str, value: str, registry: Registry) -> None:
    """Refuse the values of a component group that Hydra fails on with a traceback: a list
    (``+space=[a,b]``), a number or boolean (``+trainer=2.5``, ``~task=0``)."""
    options = budget_names() if group == "budget" else registry.names(group)
    label = "budget" if group == "budget" else COMPONENT_LABELS[group]
    listing = ", ".join(options) or "(none installed)"
    if value.lstrip().startswith("["):
        raise ConfigError(
            f"'{override}' gives the {label} group a list; give one name ({prefix}{group}=NAME), or sweep names "
            f"with -m {prefix}{group}=a,b. Options: {listing}."
        )
    if not re.fullmatch(r"(?i)[-+]?[\d.e_]+|true|false|null|nan|inf", value.strip()):
        return
    if prefix == "~":
        raise ConfigError(
            f"'{override}' removes the {label} group only if its option is '{value}', which is not a name; write "
            f"'~{group}' to remove it whatever it is, or '~{group}=NAME'. Options: {listing}."
        )
    if not re.fullmatch(r"\d+", value.strip()):  # a whole number is looked up as a name (and not found)
        raise ConfigError(f"'{override}' does not name a {label}: '{value}' is a value, not a name. Options: "
                          f"{listing}.")


def _raise_unknown(registry: Registry, group: str, value: str) -> None:
    registry.get(group, value)
