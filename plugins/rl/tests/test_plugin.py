"""The plugin's registration and config files, composed by Hydra and built for every budget."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf
from rl_toys import make_ctx

from coopt_core import hydra_support
from coopt_core.registry import get_registry

CONFIGS = {"trainer": ["ppo"], "controller": ["mlp"], "distribution": ["gmm"], "algorithm": ["cmaes", "bayesopt"]}


def _compose(overrides: list[str]):
    hydra_support.install(get_registry())
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="coopt_conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=overrides)
    OmegaConf.resolve(cfg)
    return cfg


@pytest.mark.parametrize("budget", ["smoke", "default", "paper"])
def test_every_config_builds_its_component(tmp_path, budget):
    for group, names in CONFIGS.items():
        for name in names:
            cfg = _compose([f"+{group}={name}", "+controller=mlp" if group != "controller" else "seed=0",
                            f"budget={budget}"])
            ctx = make_ctx(tmp_path, {"budget": {"name": budget}, "seed": 0, "top_k": 5, group: cfg[group],
                                      "controller": cfg["controller"]})
            assert ctx.registry.get(group, name).plugin.endswith("plugin")
            extra = {"space": ctx.space} if group == "distribution" else {}
            if group == "controller":
                extra = {"obs_dim": 3, "act_dim": 2, "feat_dim": 2, "space": ctx.space, "task": ctx.task,
                         "generator": None}
            obj = ctx.make(group, **extra)
            assert obj.name == name
            if group == "trainer":
                obj.setup(ctx)
                assert obj.controller.hparams["hidden"] == [128, 128, 128]
                assert obj.config.n_steps == {"smoke": 64}.get(budget, 512)


def test_ppo_defaults_live_in_its_config_class():
    from coopt_rl.trainer import PPOTrainerConfig

    cfg = _compose(["+trainer=ppo", "budget=default"])
    node = OmegaConf.to_container(cfg.trainer)
    defaults = {k: v for k, v in vars(PPOTrainerConfig()).items() if k not in ("n_steps", "epochs")}
    assert {k: node[k] for k in defaults} == defaults and node["name"] == "ppo"


def test_retired_ppo_parameters_say_where_they_went():
    from coopt_rl.trainer import PPOTrainer

    from coopt_core.errors import ConfigError

    with pytest.raises(ConfigError, match="controller.hidden"):
        PPOTrainer(hidden=[64])
    with pytest.raises(ConfigError, match="Did you mean 'n_steps'"):
        PPOTrainer(n_step=64)
    with pytest.raises(ConfigError, match="must be int"):
        PPOTrainer(n_steps="many")
