"""Hook implementations: the graph-grammar design spaces of N-LIMB (thesis chapter 4)."""

from __future__ import annotations

from coopt_core.hookspecs import hookimpl
from coopt_grammar.space import ArticulatedGrammarSpace, GrammarDesignSpace, HexapodGrammarSpace, QuadrupedGrammarSpace

# PPO of the N-LIMB experiments (thesis table 4.1) on batches of mixed grammar designs padded to the
# space's largest design: rollout length 128 and 4 epochs follow the table (the thesis's 2048
# environments become the designs of a batch); no observation normalization (the same padded index
# is a different joint in different designs).
RUN_DEFAULTS = {
    "sim": "mujoco", "algorithm": "coopt", "trainer": "ppo", "controller": "morphology_transformer",
    "distribution": "grammar_transformer", "task": "nlimb_locomotion",
    "trainer.n_steps": "'${by_budget:{smoke: 64, default: 128, paper: 128}}'",
    "trainer.epochs": "'${by_budget:{smoke: 2, default: 4, paper: 4}}'",
    "trainer.lr_max": "0.001", "trainer.target_kl": "0.04", "trainer.vf_coef": "3.7", "trainer.norm_obs": "false",
}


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
    from coopt_grammar.transformer_policy import morphology_transformer_policy

    register(morphology_transformer_policy, name="morphology_transformer",
             description="N-LIMB actor-critic: one transformer token per rigid body, masked mixed morphologies.")


@hookimpl
def register_trainers(register):
    register(name="nlimb_ppo", retired=(
        "it was merged into trainer 'ppo', which the grammar spaces use by default with controller "
        "'morphology_transformer' and N-LIMB's PPO settings. Drop '+trainer=nlimb_ppo'; "
        "its 'policy: mlp' is now '+controller=mlp controller.log_std_init=-0.5', and its transformer settings "
        "(d_model, heads, layers, embed, transformer_hidden -> hidden, terrain_dim, dropout) are the controller's."))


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
