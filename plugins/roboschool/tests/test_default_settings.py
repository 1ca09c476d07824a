"""The Hopper space's tuned PPO setting reaches its default trainer, and only that trainer."""

from __future__ import annotations

from coopt_core.config import compose_run_config
from coopt_core.registry import get_registry
from coopt_core.resolution import resolve_components


def test_hopper_gives_its_default_trainer_the_tuned_kl_target():
    out = resolve_components(["+space=hopper"], get_registry())
    assert "+trainer=ppo" in out and "trainer.target_kl=0.01" in out
    assert compose_run_config(["+space=hopper"]).trainer.target_kl == 0.01
    # the same setting typed by the user wins; a trainer chosen by the user gets none of the defaults
    assert compose_run_config(["+space=hopper", "trainer.target_kl=0.03"]).trainer.target_kl == 0.03
    assert compose_run_config(["+space=hopper", "+trainer=ppo"]).trainer.target_kl == 0.02
    # other Roboschool robots keep the trainer's own default
    assert compose_run_config(["+space=walker"]).trainer.target_kl == 0.02
