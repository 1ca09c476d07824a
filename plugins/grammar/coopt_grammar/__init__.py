"""Context-free graph grammars of robot morphologies for coopt (thesis chapter 4, N-LIMB).

Importing the package registers the gymnasium ids ``coopt/Grammar-{mujoco,pybullet}-v0``.
"""

from coopt_grammar import gym_envs as _gym_envs  # noqa: F401  (registers the ids)
from coopt_grammar.counting import Counter
from coopt_grammar.derivation import Derivation
from coopt_grammar.grammar import Grammar, GrammarError, RhsEdge, RhsNode, Rule, Symbol, start_graph
from coopt_grammar.loader import grammar_from_dict, grammar_from_yaml, load_grammar

__all__ = [
    "Counter",
    "Derivation",
    "Grammar",
    "GrammarError",
    "RhsEdge",
    "RhsNode",
    "Rule",
    "Symbol",
    "grammar_from_dict",
    "grammar_from_yaml",
    "load_grammar",
    "start_graph",
]
