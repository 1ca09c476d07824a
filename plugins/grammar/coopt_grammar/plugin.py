"""Hook implementations: the graph-grammar design spaces of N-LIMB (thesis chapter 4)."""

from __future__ import annotations

from coopt_core.hookspecs import hookimpl
from coopt_grammar.space import ArticulatedGrammarSpace, GrammarDesignSpace, HexapodGrammarSpace, QuadrupedGrammarSpace

RUN_DEFAULTS = {"sim": "mujoco", "algorithm": "coopt", "trainer": "nlimb_ppo", "distribution": "grammar_transformer",
                "task": "nlimb_locomotion"}


@hookimpl
def register_design_spaces(register):
    register(HexapodGrammarSpace, name="hexapod_grammar",
             description="N-LIMB hexapod graph grammar: 5,992,704 quadrupeds and hexapods (exact count).",
             defaults=dict(RUN_DEFAULTS))
    register(QuadrupedGrammarSpace, name="quadruped_grammar",
             description="N-LIMB quadruped graph grammar: 20,736 quadrupeds (exact count).",
             defaults=dict(RUN_DEFAULTS))
    register(ArticulatedGrammarSpace, name="articulated_grammar",
             description="Robots of any graph grammar file (space.grammar=path.yaml) compiled to rigid bodies.",
             defaults=dict(RUN_DEFAULTS))
    register(GrammarDesignSpace, name="graph_grammar",
             description="The derivations of any graph grammar (space.grammar=path.yaml), not compiled.")


@hookimpl
def register_distributions(register):
    from coopt_grammar.autoregressive import GrammarTransformerDistribution

    register(GrammarTransformerDistribution, name="grammar_transformer",
             description="N-LIMB autoregressive transformer over a grammar's expansion rules, trained by PPO.")


@hookimpl
def register_controllers(register):
    from coopt_grammar.transformer_policy import MorphologyTransformerPolicy

    register(MorphologyTransformerPolicy, name="morphology_transformer",
             description="N-LIMB actor-critic: one transformer token per rigid body, masked mixed morphologies.")


@hookimpl
def register_trainers(register):
    try:
        from coopt_grammar.trainer import NlimbPPOTrainer
    except ImportError:  # coopt_rl (PPO) is not installed
        return
    register(NlimbPPOTrainer, name="nlimb_ppo",
             description="PPO over grammar designs of any size: fixed padding + morphology-aware transformer.")


@hookimpl
def register_tasks(register):
    try:
        from coopt_grammar.task import NlimbLocomotionTask
    except ImportError:  # coopt_robot is not installed
        return
    register(NlimbLocomotionTask, name="nlimb_locomotion",
             description="N-LIMB locomotion (table 4.1 reward) on Flat/Gaps/Walls height fields (task.terrain=...).")


@hookimpl
def register_config_dirs():
    return ["pkg://coopt_grammar.conf"]
