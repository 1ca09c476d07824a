"""Context-free graph grammars of robot morphologies for coopt (thesis chapter 4, N-LIMB)."""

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
