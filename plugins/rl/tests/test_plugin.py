"""The plugin's registration and config files, built for every budget."""

from __future__ import annotations

from importlib import resources

import pytest
from omegaconf import OmegaConf
from rl_toys import make_ctx

from coopt_core.hydra_support import register_resolvers

CONFIGS = {"trainer": ["ppo"], "distribution": ["gmm"], "algorithm": ["cmaes", "bayesopt"]}


@pytest.mark.parametrize("budget", ["smoke", "default", "paper"])
def test_every_config_builds_its_component(tmp_path, budget):
    register_resolvers()
    conf = resources.files("coopt_rl") / "conf"
    for group, names in CONFIGS.items():
        for name in names:
            node = OmegaConf.load(str(conf / group / f"{name}.yaml"))
            root = OmegaConf.create({"budget": {"name": budget}, "seed": 0, "top_k": 5, group: node})
            ctx = make_ctx(tmp_path, root)
            assert ctx.registry.get(group, name).plugin.endswith("plugin")
            obj = ctx.make(group, **({"space": ctx.space} if group == "distribution" else {}))
            assert obj.name == name
            if group == "trainer":
                obj.setup(ctx)
                assert obj.controller.hparams["hidden"] == [128, 128, 128]
