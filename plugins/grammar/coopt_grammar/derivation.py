"""Derivation trees: which rule expanded each non-terminal of a design.

In a context-free grammar the order in which non-terminals are expanded does not change the final
graph, so a design *is* its derivation tree: a rule, and one sub-derivation per non-terminal slot
of that rule's right-hand side (:meth:`Grammar.slots`, nodes first, then edges). Its preorder list
of rule names is unambiguous (each rule says how many slots follow) and is what JSON stores.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from coopt_core.errors import InvalidDesignError, did_you_mean
from coopt_grammar.grammar import START_RULE, Grammar


@dataclass(frozen=True)
class Derivation:
    """A derivation tree (hashable, immutable).

    Attributes:
        rule: Rule name (:data:`~coopt_grammar.grammar.START_RULE` at the top).
        children: One derivation per slot of the rule, in slot order.
    """

    rule: str
    children: tuple[Derivation, ...] = ()

    def preorder(self) -> list[str]:
        """Rule names in preorder, without the start pseudo-rule."""
        out: list[str] = []
        stack = [self]
        while stack:
            d = stack.pop()
            if d.rule != START_RULE:
                out.append(d.rule)
            stack.extend(reversed(d.children))
        return out

    def rule_counts(self) -> dict[str, int]:
        """How often each rule is used."""
        out: dict[str, int] = {}
        for r in self.preorder():
            out[r] = out.get(r, 0) + 1
        return out

    def __str__(self) -> str:
        return " ".join(self.preorder())


def parse_preorder(grammar: Grammar, rules: Sequence[str]) -> Derivation:
    """Rebuild a derivation tree from its preorder rule names, checking every rule fits its slot.

    Raises:
        InvalidDesignError: naming the first rule that is unknown, does not rewrite the slot's symbol,
            or is missing / left over.
    """
    names = [str(r) for r in rules]
    pos = 0

    def build(rule_name: str, expect: str | None) -> Derivation:
        nonlocal pos
        rule = grammar.rule(rule_name) if rule_name == START_RULE or rule_name in grammar.rule_by_name else None
        if rule is None:
            raise InvalidDesignError(
                f"Design of grammar '{grammar.name}': unknown rule '{rule_name}' at position {pos - 1}."
                f"{did_you_mean(rule_name, grammar.rule_by_name)}"
            )
        if expect is not None and rule.lhs != expect:
            options = [r.name for r in grammar.rules_for.get(expect, [])]
            raise InvalidDesignError(
                f"Design of grammar '{grammar.name}': rule '{rule_name}' at position {pos - 1} rewrites "
                f"'{rule.lhs}', but the next non-terminal to expand is '{expect}' (rules: {options})."
            )
        kids = []
        for slot in grammar.slots(rule):
            if pos >= len(names):
                options = [r.name for r in grammar.rules_for.get(slot.symbol, [])]
                raise InvalidDesignError(
                    f"Design of grammar '{grammar.name}' is incomplete: {len(names)} rules given, and "
                    f"non-terminal '{slot.symbol}' still needs one of {options}."
                )
            pos += 1
            kids.append(build(names[pos - 1], slot.symbol))
        return Derivation(rule.name, tuple(kids))

    tree = build(START_RULE, None)
    if pos != len(names):
        raise InvalidDesignError(
            f"Design of grammar '{grammar.name}' has {len(names) - pos} rule(s) left over after the derivation "
            f"is complete: {names[pos:]}."
        )
    return tree


def check_derivation(grammar: Grammar, design: Any) -> Derivation:
    """Validate a :class:`Derivation` (or a preorder list / JSON dict) against ``grammar``."""
    if isinstance(design, Derivation):
        if design.rule != START_RULE:
            raise InvalidDesignError(
                f"A design of grammar '{grammar.name}' must start at the start graph, not at rule '{design.rule}'."
            )
        return parse_preorder(grammar, design.preorder())
    if isinstance(design, dict):
        return from_json(grammar, design)
    if isinstance(design, (list, tuple)) and all(isinstance(r, str) for r in design):
        return parse_preorder(grammar, design)
    raise InvalidDesignError(
        f"A design of grammar '{grammar.name}' is a Derivation, a list of rule names or its JSON dict; "
        f"got {type(design).__name__}: {design!r}."
    )


def to_json(grammar: Grammar, design: Derivation) -> dict[str, Any]:
    """``{"grammar": name, "rules": [preorder rule names]}``."""
    return {"grammar": grammar.name, "rules": design.preorder()}


def from_json(grammar: Grammar, data: Any) -> Derivation:
    """Inverse of :func:`to_json`; accepts the bare list of rule names as well."""
    if isinstance(data, dict):
        unknown = [str(k) for k in data if k not in ("grammar", "rules")]
        if unknown:
            raise InvalidDesignError(f"A grammar design's JSON has the keys 'grammar' and 'rules'; got '{unknown[0]}'."
                                     f"{did_you_mean(unknown[0], ('grammar', 'rules'))}")
        if data.get("grammar", grammar.name) != grammar.name:
            raise InvalidDesignError(
                f"This design belongs to grammar '{data.get('grammar')}', not '{grammar.name}'."
            )
        if not isinstance(data.get("rules"), list):
            raise InvalidDesignError(f"A grammar design's JSON needs a list 'rules'; got {data!r}.")
        data = data["rules"]
    if not isinstance(data, list):
        raise InvalidDesignError(f"A grammar design's JSON is a dict or list of rule names; got {data!r}.")
    return parse_preorder(grammar, data)
