"""User errors: one paragraph, exit code 2, no traceback, nothing written."""

from __future__ import annotations

import textwrap
import types

import pytest

from coopt_core import cli as coopt_cli
from coopt_core import registry as registry_module
from coopt_core.registry import Registry

# A second plugin: a simulator for another design kind, a space no simulator accepts, and a space
# whose defaults name a trainer that is not installed.
OTHER_PLUGIN = textwrap.dedent("""
    from coopt_core import BoxDesignSpace, EpisodicSimulator, hookimpl

    class Lonely(BoxDesignSpace):
        kind = "lonely"

        def __init__(self):
            super().__init__(["x"], [0.0], [1.0])

    class Bare(BoxDesignSpace):
        kind = "other"

        def __init__(self):
            super().__init__(["x"], [0.0], [1.0])

    class OtherSim(EpisodicSimulator):
        accepts = ("other",)

        def _make_env(self, *args):
            raise NotImplementedError

    @hookimpl
    def register_simulators(register):
        register(OtherSim, name="other_sim")

    @hookimpl
    def register_design_spaces(register):
        register(Lonely, name="lonely_space", defaults={"algorithm": "coopt"})
        register(Bare, name="bare_space", defaults={"algorithm": "coopt", "trainer": "not_installed"})
""")


@pytest.fixture
def run_inprocess(example_registry, monkeypatch, tmp_path, capsys):
    """Call ``coopt`` in this process with the example plugin and OTHER_PLUGIN registered."""
    other = types.ModuleType("other_test_plugin")
    exec(OTHER_PLUGIN, other.__dict__)
    import coopt_pendulum_example.plugin as example

    reg = Registry(plugins=[example, other], load_entry_points=False)
    monkeypatch.setattr(registry_module, "_REGISTRY", reg)
    monkeypatch.chdir(tmp_path)

    def run(*args: str) -> tuple[int, str]:
        code = coopt_cli.main(list(args))
        err = capsys.readouterr().err
        return code, err

    return run


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["+space=pendulum_armm"], ["Unknown design space 'pendulum_armm'", "Did you mean 'pendulum_arm'?"]),
        (["+space=pendulum_arm", "+sim=pendulm"], ["Unknown simulator 'pendulm'", "Did you mean 'pendulum'?"]),
        (["+space=pendulum_arm", "+trainer=cme"], ["Unknown trainer 'cme'", "Did you mean 'cem'?"]),
        (["+space=pendulum_arm", "+sim=other_sim"], ["cannot simulate design space 'pendulum_arm'", "pendulum"]),
        (["+space=pendulum_arm", "budget=smoke", "trainer.population=many"],
         ["'trainer.population'", "must be int", "'many'"]),
        (["+space=pendulum_arm", "budget=smoke", "+trainer.popsize=3"], ["no parameter 'popsize'"]),
        (["+space=pendulum_arm", "budget=smoke", "trainer.populaton=3"],
         ["Unknown 'trainer' setting 'populaton'", "Did you mean 'population'?", "'+trainer.populaton=...'"]),
        (["+space=pendulum_arm", "budget=smoke", "algorithm.total_steps=0"], ["algorithm.total_steps must be >= 1"]),
        (["+space=pendulum_arm", "budget=smoke", "algorithm.fresh_mode_controller=yes"],
         ["'algorithm.fresh_mode_controller'", "must be bool", "'yes'"]),
        (["+space=lonely_space"], ["No installed simulator accepts", "lonely"]),
        (["+space=bare_space"], ["Algorithm 'coopt' needs a trainer", "'not_installed'", "cem"]),
        (["+space=bare_space", "+trainer=cem"], ["Algorithm 'coopt' needs a design distribution", "uniform"]),
        (["+space=pendulum_arm", "budget=tiny"], ["Unknown budget 'tiny'", "'smoke'"]),
        (["+space=pendulum_arm", "budget=smoke", "algo.total_steps=3"],
         ["Unknown config group 'algo'", "Did you mean 'algorithm'?", "'+GROUP=NAME'"]),
        (["+space=pendulum_arm", "budget=smoke", "+space._target_=os.system"],
         ["'space._target_' is not allowed", "registered components"]),
        (["+space=pendulum_arm", "budget=smoke", "+trainer.extra={_target_: os.system}"],
         ["'trainer.extra._target_' is not allowed"]),
        (["+space=pendulum_arm", "budget=smoke", "+algorithm=fixed_design", "algorithm.design=nowhere/best.json"],
         ["design file 'nowhere/best.json' does not exist", "designs/best.json"]),
        (["+space=pendulum_arm", "budget=smoke", "+algorithm=fixed_design", "algorithm.design=[0.5,nan]"],
         ["is nan; allowed range"]),
    ],
)
def test_bad_input_is_one_clear_error(run_inprocess, tmp_path, args, fragments):
    code, err = run_inprocess("run", *args)
    assert code == 2, err
    assert "Traceback" not in err
    for frag in fragments:
        assert frag in err, (frag, err)
    assert not list(tmp_path.rglob("summary.json")) and not list(tmp_path.rglob("metrics.jsonl"))


def test_numbers_in_messages_are_plain_numbers():
    import numpy as np

    from coopt_core.errors import shown

    assert shown(np.float64("nan")) == "nan" and shown(np.int64(3)) == "3" and shown(np.ones(2)) == "[1.0, 1.0]"
    assert shown("a") == "'a'" and shown(1.5) == "1.5"


def test_fixed_design_trains_the_design_in_another_runs_best_json(run_inprocess, tmp_path):
    code, err = run_inprocess("run", "+space=pendulum_arm", "budget=smoke", "threads=1", "progress=false",
                              "+algorithm=random_search", "hydra.run.dir=first")
    assert code == 0, err
    best = tmp_path / "first" / "designs" / "best.json"
    code, err = run_inprocess("run", "+space=pendulum_arm", "budget=smoke", "threads=1", "progress=false",
                              "+algorithm=fixed_design", f"algorithm.design={best}", "hydra.run.dir=second")
    assert code == 0, err
    import json

    first = json.loads(best.read_text())["design"]
    assert json.loads((tmp_path / "second" / "summary.json").read_text())["best_design"] == first
