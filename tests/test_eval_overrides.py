"""Transfer-evaluation overrides of ``coopt eval``: only existing simulator and task keys change."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from coopt_core.errors import ConfigError
from coopt_core.eval_overrides import apply_eval_overrides


@pytest.fixture
def cfg():
    return OmegaConf.create({"seed": 0, "space": {"name": "s"}, "algorithm": {"name": "a", "lr": 0.1},
                             "sim": {"name": "soft_fem", "mode": "reduced", "friction": 1.2,
                                     "pressure_map": {"real": [10.0, 90.0]}},
                             "task": {"name": "crawl", "episode_seconds": 20.0}})


def test_overrides_change_a_copy_with_typed_values(cfg):
    out, tag = apply_eval_overrides(cfg, ["sim.mode=full", "sim.friction=0.8", "task.episode_seconds=40",
                                          "sim.pressure_map.real=[5,80]"])
    assert (out.sim.mode, out.sim.friction, out.task.episode_seconds) == ("full", 0.8, 40)
    assert list(out.sim.pressure_map.real) == [5, 80]
    assert (cfg.sim.mode, cfg.sim.friction) == ("reduced", 1.2)  # the run's own config is untouched
    assert tag == "_sim.mode=full_sim.friction=0.8_task.episode_seconds=40_sim.pressure_map.real=-5-80-"
    assert apply_eval_overrides(cfg, []) == (cfg, "")
    added, tag = apply_eval_overrides(cfg, ["+sim.preset=accurate"])  # a key the run predates
    assert added.sim.preset == "accurate" and "preset" not in cfg.sim and tag == "_sim.preset=accurate"


@pytest.mark.parametrize("override, fragment", [
    ("sim.fricton=0.8", "no key 'sim.fricton'. Did you mean 'friction'? Valid keys of sim: friction, mode, name"),
    ("sim.pressure_map.rael=[1,2]", "Did you mean 'real'?"),
    ("algorithm.lr=0.2", "cannot change 'algorithm.lr': only the simulator and the task"),
    ("space.name=x", "cannot change 'space.name'"),
    ("sim.name=mujoco", "not the component itself"),
    ("sim", "is not a setting change"),
    ("+sim.mode=full", "already has 'sim.mode'; change it with 'sim.mode=...' (no '+')"),
    ("+algorithm.lr=1", "cannot change 'algorithm.lr'"),
    ("=1", "is not a setting change"),
])
def test_bad_overrides_name_the_key_and_the_options(cfg, override, fragment):
    with pytest.raises(ConfigError) as err:
        apply_eval_overrides(cfg, [override])
    assert fragment in str(err.value)
