"""Helpers for testing grammars: small example grammars and an independent brute-force enumerator.

:func:`brute_force` lets a grammar author check that a grammar is unambiguous: its number of distinct
graphs must equal :attr:`Counter.total`.
"""

from __future__ import annotations

from typing import Any

TINY = """
name: tiny
symbols:
  nonterminal_nodes: [START, LIMB, LP]
  nonterminal_edges: [J]
  terminal_nodes: [BODY, BIG, SMALL]
  terminal_edges: [HINGE, BALL]
start: START
rules:
  - {name: body, lhs: START, nodes: {b: BODY, l: LIMB}, edges: [{from: b, to: l, symbol: J, mirror: true}]}
  - {name: one, lhs: LIMB, nodes: {x: LP}}
  - {name: two, lhs: LIMB, nodes: {x: LP, y: LP}, edges: [[x, J, y]]}
  - {name: big, lhs: LP, nodes: {x: BIG}}
  - {name: small, lhs: LP, nodes: {x: SMALL}}
  - {lhs: J, choices: [HINGE, BALL]}
"""

# recursive: a spine of any length, each segment with a mirrored pair of legs or none
CHAIN = """
name: chain
symbols:
  nonterminal_nodes: [SPINE, LEG]
  nonterminal_edges: [J]
  terminal_nodes: [SEG, FOOT, SHIN]
  terminal_edges: [HINGE, BALL, FIXED]
start: {nodes: {head: SEG, s: SPINE}, edges: [[head, J, s]]}
rules:
  - {name: end, lhs: SPINE, nodes: {x: SEG}}
  - {name: grow, lhs: SPINE, nodes: {x: SEG, rest: SPINE}, edges: [[x, J, rest]]}
  - {name: legs, lhs: SPINE, nodes: {x: SEG, l: LEG, rest: SPINE}, edges: [[x, J, rest], [x, FIXED, l, mirror]]}
  - {name: foot, lhs: LEG, nodes: {f: FOOT}}
  - {name: shin, lhs: LEG, nodes: {s: SHIN, f: FOOT}, edges: [[s, HINGE, f]]}
  - {lhs: J, choices: [HINGE, BALL]}
"""

# a rule whose anchor differs from its root, and a non-terminal root
ANCHOR = """
name: anchor
symbols:
  nonterminal_nodes: [PAIR, X]
  nonterminal_edges: [E]
  terminal_nodes: [A, B, C]
  terminal_edges: [E1, E2, E3]
start: {nodes: {p: PAIR, q: X}, edges: [[p, E, q]]}
rules:
  - {name: pair, lhs: PAIR, nodes: {top: X, bottom: A}, edges: [[top, E, bottom]], anchor: bottom}
  - {name: pair_flip, lhs: PAIR, nodes: {top: A, bottom: X}, edges: [[top, E, bottom, mirror]]}
  - {name: xa, lhs: X, nodes: {n: A}}
  - {name: xb, lhs: X, nodes: {n: B}}
  - {name: xbc, lhs: X, nodes: {n: B, m: C}, edges: [[n, E3, m]]}
  - {lhs: E, choices: [E1, E2]}
"""


def brute_force(grammar: Any, max_nodes: int) -> set:
    """Distinct complete graphs, found by rewriting sentential forms in every possible order.

    Independent of the counting code: forms are nested tuples ``(symbol, children)`` with children
    ``(edge_symbol, mirror, child)`` kept sorted (trees compared up to child order); a mirrored
    subtree is kept once, as the grammar requires both copies to be identical.
    """
    def rhs_tree(rule, inherited):
        by_parent = {}
        for e in rule.edges:
            by_parent.setdefault(e.parent, []).append(e)
        sym = {n.name: n.symbol for n in rule.nodes}

        def build(name):
            kids = [(e.symbol, e.mirror, build(e.child)) for e in by_parent.get(name, [])]
            if name == rule.anchor:
                kids += list(inherited)
            return (sym[name], tuple(sorted(kids, key=repr)))

        return build(rule.root)

    def nodes(form, mult=1):
        sym, kids = form
        return mult + sum(nodes(c, mult * (2 if m else 1)) for _, m, c in kids)

    def expansions(form):
        sym, kids = form
        if not grammar.is_terminal(sym):
            for r in grammar.rules_for[sym]:
                yield rhs_tree(r, kids)
        for i, (esym, mirror, child) in enumerate(kids):
            if not grammar.is_terminal(esym):
                for r in grammar.rules_for[esym]:
                    new = list(kids)
                    new[i] = (r.symbol, mirror, child)
                    yield (sym, tuple(sorted(new, key=repr)))
            for sub in expansions(child):
                new = list(kids)
                new[i] = (esym, mirror, sub)
                yield (sym, tuple(sorted(new, key=repr)))

    def complete(form):
        sym, kids = form
        return grammar.is_terminal(sym) and all(grammar.is_terminal(e) and complete(c) for e, _, c in kids)

    start = rhs_tree(grammar.start, ())
    seen, frontier, done = {start}, [start], set()
    while frontier:
        nxt = []
        for form in frontier:
            if complete(form):
                done.add(form)
                continue
            for f in expansions(form):
                if f not in seen and nodes(f) <= max_nodes:
                    seen.add(f)
                    nxt.append(f)
        frontier = nxt
    return done
