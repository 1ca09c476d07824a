"""Run inside an environment that holds one plugin and its declared requirements only
(``test_plugin_extras.py`` makes it): what its registered components need must be there.

Usage: ``python plugin_probe.py PLUGIN PACKAGE... [--toy-search ALGORITHM...]``, PLUGIN the
plugin's entry-point name, or ``-`` for a library without one. It checks that the plugin loads
and registers components, imports every module of its packages, builds every registered component whose default
config is all it needs (the others take what a run gives them: a space, sizes), and with
``--toy-search`` runs each named design search for a few designs on the toy problem of
``plugins/rl/tests/rl_toys.py`` (libraries such as Optuna import some of their requirements only
when used). Prints one line per check and exits with 1 on the first import that fails.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    plugin, rest = argv[0], argv[1:]
    packages = rest[: rest.index("--toy-search")] if "--toy-search" in rest else rest
    searches = rest[rest.index("--toy-search") + 1:] if "--toy-search" in rest else []
    from coopt_core.config import compose_component
    from coopt_core.registry import Registry

    registry = Registry()
    if registry.broken:
        print("broken: " + "; ".join(f"{b.name}: {b.reason}" for b in registry.broken))
        return 1
    for package in packages:
        module = importlib.import_module(package)
        for info in pkgutil.walk_packages(module.__path__, prefix=f"{package}."):
            importlib.import_module(info.name)
        print(f"imported {package} and its modules")
    for group, table in registry.components.items():
        for name, comp in table.items():
            if comp.plugin != plugin:
                continue
            node = compose_component(registry, group, name)
            given = set(node) - {"name"}
            needed = [p.name for p in inspect.signature(comp.factory).parameters.values()
                      if p.default is p.empty and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
                      and p.name not in given]
            if needed:
                print(f"{group}/{name}: takes {', '.join(needed)} from a run")
                continue
            registry.create_from_config(group, node)
            print(f"{group}/{name}: built")
    if plugin != "-" and not any(c.plugin == plugin for table in registry.components.values() for c in table.values()):
        print(f"plugin '{plugin}' registers no component: its entry point is not installed")
        return 1
    for search in searches:
        toy_search(search)
        print(f"algorithm/{search}: ran on the toy problem")
    return 0


def toy_search(algorithm: str) -> None:
    """A few designs of a design search with ``ppo`` on ``rl_toys``' point mass."""
    from omegaconf import OmegaConf

    sys.path.insert(0, str(ROOT / "plugins" / "rl" / "tests"))
    import coopt_rl.plugin
    from rl_toys import SMALL_MLP, SMALL_PPO, ToySim, toy_space

    from coopt_core.hookspecs import Register, hookimpl
    from coopt_core.registry import Registry
    from coopt_core.runner import Run

    class Toys:
        @hookimpl
        def register_design_spaces(self, register: Register) -> None:
            register(toy_space, name="toy_box")

        @hookimpl
        def register_simulators(self, register: Register) -> None:
            register(ToySim, name="toy")

    cfg = OmegaConf.create({
        "seed": 0, "threads": 1, "progress": False, "checkpoint_every": 100, "keep_checkpoints": [], "top_k": 1,
        "budget": {"name": "smoke"}, "space": {"name": "toy_box"}, "sim": {"name": "toy"},
        "trainer": {**SMALL_PPO, "epochs": 1}, "controller": SMALL_MLP,
        "algorithm": {"name": algorithm, "total_steps": 4 * 40, "num_designs": 4, "steps_per_iter": 40, "envs": 2,
                      "eval_episodes": 1},
    })
    registry = Registry(plugins=[coopt_rl.plugin, Toys()], load_entry_points=False)
    with tempfile.TemporaryDirectory() as run_dir:
        Run(cfg, Path(run_dir), registry=registry).execute()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
