"""pluggy hook specifications: what a coopt plugin can contribute.

A plugin is a module (or object) with functions marked ``@coopt_core.hookimpl`` and named like the
specs below, exposed through the ``coopt`` entry-point group::

    [project.entry-points.coopt]
    my_plugin = "my_package.plugin"

Each ``register_*`` hook receives a ``register`` callable::

    register(factory, name="my_space", description="One line.", defaults={...})

``factory`` is a class or function whose keyword arguments are the component's config parameters.
``defaults`` (optional) names the components a run uses with this one when the command line does
not, e.g. a space's ``{"algorithm": "coopt", "trainer": "ppo"}`` or a trainer's ``{"controller":
"mlp"}`` (the space's choices win over the simulator's, which win over the trainer's), and settings
of those default components as ``{"trainer.n_steps": 128}``.

A component that was removed or renamed stays known by name, so that an old config gets a clear
error::

    register(name="old_name", retired="it was merged into 'new_name'; use +trainer=new_name.")
"""

from __future__ import annotations

from collections.abc import Callable

import pluggy

PROJECT = "coopt"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

Register = Callable[..., None]


@hookspec
def register_design_spaces(register: Register) -> None:
    """Register :class:`~coopt_core.design_space.DesignSpace` factories."""


@hookspec
def register_simulators(register: Register) -> None:
    """Register :class:`~coopt_core.simulator.Simulator` factories."""


@hookspec
def register_tasks(register: Register) -> None:
    """Register :class:`~coopt_core.task.Task` factories."""


@hookspec
def register_controllers(register: Register) -> None:
    """Register :class:`~coopt_core.controller.Controller` factories."""


@hookspec
def register_distributions(register: Register) -> None:
    """Register :class:`~coopt_core.distribution.DesignDistribution` factories."""


@hookspec
def register_trainers(register: Register) -> None:
    """Register :class:`~coopt_core.trainer.ControllerTrainer` factories."""


@hookspec
def register_algorithms(register: Register) -> None:
    """Register :class:`~coopt_core.algorithm.Algorithm` factories."""


@hookspec
def register_loggers(register: Register) -> None:
    """Register :class:`~coopt_core.loggers.RunLogger` factories (chosen with the run-level ``loggers`` list)."""


@hookspec
def register_config_dirs() -> list[str]:  # type: ignore[empty-body]
    """Return Hydra search-path entries holding this plugin's config groups, e.g. ``["pkg://my_pkg.conf"]``."""


def component_hooks() -> dict[str, str]:
    """Map each component type (also its config group) to the hook that registers it."""
    return {
        "space": "register_design_spaces",
        "sim": "register_simulators",
        "task": "register_tasks",
        "controller": "register_controllers",
        "distribution": "register_distributions",
        "trainer": "register_trainers",
        "algorithm": "register_algorithms",
    }


def run_level_hooks() -> dict[str, str]:
    """Map each component type that a run-level key chooses (not a config group: no YAML file, its
    settings are the factory's keyword defaults) to the hook that registers it."""
    return {"logger": "register_loggers"}


def all_component_hooks() -> dict[str, str]:
    """:func:`component_hooks` and :func:`run_level_hooks`: every type the registry holds."""
    return {**component_hooks(), **run_level_hooks()}


COMPONENT_LABELS: dict[str, str] = {
    "space": "design space",
    "sim": "simulator",
    "task": "task",
    "controller": "controller",
    "distribution": "design distribution",
    "trainer": "trainer",
    "algorithm": "algorithm",
    "logger": "run logger",
}

