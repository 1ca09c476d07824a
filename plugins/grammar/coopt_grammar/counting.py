"""Exact counting, ranking and uniform sampling of a grammar's designs by dynamic programming.

For every symbol ``s`` we compute the counting polynomial ``P_s[n]`` = number of derivation trees of
``s`` whose graph has exactly ``n`` nodes (mirrored copies counted), truncated at ``max_nodes``:

    P_s(x) = sum over rules r of s:  x^{t_r} * prod over slots (sym, m) of r:  P_sym(x^m)

where ``t_r`` is the number of terminal nodes the rule creates itself. Edge symbols carry no nodes,
so their polynomial is a constant. The system is solved by fixed-point iteration, which also
handles recursive grammars (then ``max_nodes`` is required). Counts are Python integers, so they
are exact however large. Designs are ordered by node count, then rule order, then slot by slot;
:meth:`Counter.unrank` maps an index to a derivation, and uniform sampling is ``unrank`` of a
uniform integer — exactly uniform over all designs, with no enumeration.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from coopt_grammar.derivation import Derivation
from coopt_grammar.grammar import START_RULE, Grammar, GrammarError, Rule, Slot

Poly = list[int]


def _mul(a: Poly, b: Poly, cap: int) -> Poly:
    out = [0] * (cap + 1)
    for i, x in enumerate(a):
        if x:
            for j in range(cap + 1 - i):
                if b[j]:
                    out[i + j] += x * b[j]
    return out


def _stretch(p: Poly, m: int, cap: int) -> Poly:
    """P(x^m), truncated."""
    out = [0] * (cap + 1)
    for i, x in enumerate(p):
        if i * m > cap:
            break
        out[i * m] += x
    return out


def randbelow(rng: np.random.Generator, n: int) -> int:
    """A uniform integer in ``[0, n)`` for arbitrarily large ``n`` (rejection over 62-bit chunks)."""
    if n <= 0:
        raise ValueError("n must be positive")
    if n < 2**62:
        return int(rng.integers(0, n))
    bits = n.bit_length()
    while True:
        value, have = 0, 0
        while have < bits:
            value = (value << 62) | int(rng.integers(0, 2**62))
            have += 62
        value >>= have - bits
        if value < n:
            return value


class Counter:
    """Counting polynomials of a grammar and the ranking built on them.

    Args:
        grammar: The grammar.
        max_nodes: Largest number of graph nodes a design may have. Required when the grammar is
            recursive (infinitely many designs); for other grammars it optionally restricts them.

    Raises:
        GrammarError: If the grammar is recursive and ``max_nodes`` is None, or ``max_nodes < 1``.
    """

    def __init__(self, grammar: Grammar, max_nodes: int | None = None) -> None:
        self.grammar = grammar
        if max_nodes is None:
            if grammar.is_recursive():
                raise GrammarError(
                    f"Grammar '{grammar.name}' is recursive, so it generates infinitely many designs; give "
                    "'max_nodes' to count and sample the designs with at most that many nodes."
                )
            cap = self._max_nodes_acyclic()
        else:
            cap = int(max_nodes)
            if cap < 1:
                raise GrammarError(f"max_nodes must be >= 1, got {max_nodes}.")
        self.max_nodes = cap
        self._t = {r.name: grammar.terminal_nodes(r) for r in grammar.all_rules()}
        self.poly = self._solve()
        self._suffix: dict[str, list[Poly]] = {r.name: self._suffixes(r) for r in grammar.all_rules()}
        self.by_size = self.rule_poly(grammar.start)
        self.total = sum(self.by_size)
        if self.total == 0:
            raise GrammarError(
                f"Grammar '{grammar.name}' has no design with at most {self.max_nodes} nodes; raise 'max_nodes'."
            )

    # -- construction ------------------------------------------------------------------------
    def _max_nodes_acyclic(self) -> int:
        g = self.grammar
        memo: dict[str, int] = {}

        def longest(sym: str) -> int:
            if sym not in memo:
                if g.is_terminal(sym):
                    memo[sym] = 1 if g.symbols[sym].kind == "node" else 0
                else:
                    memo[sym] = max(rule_max(r) for r in g.rules_for[sym])
            return memo[sym]

        def rule_max(r: Rule) -> int:
            return g.terminal_nodes(r) + sum(sl.multiplicity * longest(sl.symbol) for sl in g.slots(r))

        return max(1, rule_max(g.start))

    def _rule_poly_from(self, rule: Rule, poly: dict[str, Poly]) -> Poly:
        cap = self.max_nodes
        acc = [0] * (cap + 1)
        t = self._t[rule.name]
        if t > cap:
            return acc
        acc[t] = 1
        for slot in self.grammar.slots(rule):
            acc = _mul(acc, _stretch(poly[slot.symbol], slot.multiplicity, cap), cap)
        return acc

    def _solve(self) -> dict[str, Poly]:
        g, cap = self.grammar, self.max_nodes
        poly: dict[str, Poly] = {}
        for name, sym in g.symbols.items():
            poly[name] = [0] * (cap + 1)
            if sym.terminal:
                poly[name][1 if sym.kind == "node" else 0] = 1 if (sym.kind == "edge" or cap >= 1) else 0
        limit = (cap + 2) * (len(g.symbols) + 2) + 2
        for _ in range(limit):
            new = dict(poly)
            for sym, rules in g.rules_for.items():
                total = [0] * (cap + 1)
                for r in rules:
                    total = [a + b for a, b in zip(total, self._rule_poly_from(r, poly))]
                new[sym] = total
            if new == poly:
                return poly
            poly = new
        raise GrammarError(f"Counting the designs of grammar '{g.name}' did not converge (a cycle adds no nodes).")

    def _suffixes(self, rule: Rule) -> list[Poly]:
        """``Q[i]`` = product of the slot polynomials from slot ``i`` on (``Q[k]`` = 1)."""
        cap = self.max_nodes
        slots = self.grammar.slots(rule)
        one = [1] + [0] * cap
        out = [one]
        for slot in reversed(slots):
            out.append(_mul(_stretch(self.poly[slot.symbol], slot.multiplicity, cap), out[-1], cap))
        return out[::-1]

    # -- counts ------------------------------------------------------------------------------
    def rule_poly(self, rule: Rule) -> Poly:
        """Number of derivations through ``rule`` by node count."""
        return self._rule_poly_from(rule, self.poly)

    def count(self, symbol: str | None = None) -> int:
        """Number of designs (derivations from the start graph, or from ``symbol``) within ``max_nodes``."""
        if symbol is None:
            return self.total
        return sum(self.poly[symbol])

    def size(self, d: Derivation) -> int:
        """Number of graph nodes of a derivation (mirrored copies counted)."""
        slots = self.grammar.slots(d.rule)
        return self._t[d.rule] + sum(s.multiplicity * self.size(c) for s, c in zip(slots, d.children))

    def max_weight(self, weight: Callable[[Rule], float], per_copy: bool = True) -> float:
        """Largest total ``weight`` of the rules of one design (each application counted once per copy).

        Args:
            weight: The weight a rule adds each time it is applied, e.g. ``lambda r: 1`` gives the
                longest derivation, the number of hinges a rule's terminal edges carry gives the
                largest number of actuated joints.
            per_copy: Count a mirrored subtree once per physical copy (True: physical quantities
                such as joints) or once (False: derivation quantities such as the number of rules).

        Returns:
            The maximum over all designs within ``max_nodes`` (a max-plus dynamic programme over the
            same node-count grid as the counts; no enumeration).
        """
        g, cap = self.grammar, self.max_nodes
        neg = -math.inf
        best: dict[str, list[float]] = {}
        for name, sym in g.symbols.items():
            best[name] = [neg] * (cap + 1)
            if sym.terminal:
                best[name][1 if sym.kind == "node" else 0] = 0.0

        def rule_best(rule: Rule, table: dict[str, list[float]]) -> list[float]:
            acc = [neg] * (cap + 1)
            t = self._t[rule.name]
            if t > cap:
                return acc
            acc[t] = float(weight(rule))
            for slot in g.slots(rule):
                new = [neg] * (cap + 1)
                for i, a in enumerate(acc):
                    if a == neg:
                        continue
                    for k, b in enumerate(table[slot.symbol]):
                        j = i + k * slot.multiplicity
                        if j > cap:
                            break
                        if b != neg:
                            new[j] = max(new[j], a + (slot.multiplicity if per_copy else 1) * b)
                acc = new
            return acc

        for _ in range((cap + 2) * (len(g.symbols) + 2) + 2):
            new = dict(best)
            for sym, rules in g.rules_for.items():
                row = [neg] * (cap + 1)
                for r in rules:
                    row = [max(a, b) for a, b in zip(row, rule_best(r, best))]
                new[sym] = row
            if new == best:
                break
            best = new
        return max(rule_best(g.start, best))

    # -- ranking -----------------------------------------------------------------------------
    def unrank(self, index: int) -> Derivation:
        """The ``index``-th design (0 <= index < :attr:`total`)."""
        if not 0 <= index < self.total:
            raise IndexError(f"design index {index} out of range [0, {self.total})")
        for n, c in enumerate(self.by_size):
            if index < c:
                return self._unrank_rule(self.grammar.start, n, index)
            index -= c
        raise AssertionError("unreachable")

    def rank(self, d: Derivation) -> int:
        """Inverse of :meth:`unrank`."""
        n = self.size(d)
        if n > self.max_nodes:
            raise IndexError(f"design has {n} nodes, more than max_nodes={self.max_nodes}")
        return sum(self.by_size[:n]) + self._rank_rule(self.grammar.start, n, d)

    def _unrank_symbol(self, symbol: str, n: int, index: int) -> Derivation:
        for rule in self.grammar.rules_for[symbol]:
            rem = n - self._t[rule.name]
            c = self._suffix[rule.name][0][rem] if rem >= 0 else 0
            if index < c:
                return self._unrank_rule(rule, n, index)
            index -= c
        raise AssertionError("index beyond the count of symbol")

    def _unrank_rule(self, rule: Rule, n: int, index: int) -> Derivation:
        slots = self.grammar.slots(rule)
        q = self._suffix[rule.name]
        rem = n - self._t[rule.name]
        kids = []
        for i, slot in enumerate(slots):
            p = self.poly[slot.symbol]
            for k in range(rem // slot.multiplicity + 1):
                rest = rem - k * slot.multiplicity
                block = p[k] * q[i + 1][rest]
                if index < block:
                    kids.append(self._unrank_symbol(slot.symbol, k, index // q[i + 1][rest]))
                    index %= q[i + 1][rest]
                    rem = rest
                    break
                index -= block
            else:
                raise AssertionError("index beyond the count of rule")
        return Derivation(rule.name, tuple(kids))

    def _rank_symbol(self, symbol: str, n: int, d: Derivation) -> int:
        offset = 0
        for rule in self.grammar.rules_for[symbol]:
            if rule.name == d.rule:
                return offset + self._rank_rule(rule, n, d)
            rem = n - self._t[rule.name]
            offset += self._suffix[rule.name][0][rem] if rem >= 0 else 0
        raise AssertionError(f"rule {d.rule} does not rewrite {symbol}")

    def _rank_rule(self, rule: Rule, n: int, d: Derivation) -> int:
        slots: Sequence[Slot] = self.grammar.slots(rule)
        q = self._suffix[rule.name]
        rem = n - self._t[rule.name]
        index = 0
        for i, (slot, child) in enumerate(zip(slots, d.children)):
            p = self.poly[slot.symbol]
            k_child = self.size(child)
            for k in range(k_child):
                rest = rem - k * slot.multiplicity
                if rest < 0:
                    break
                index += p[k] * q[i + 1][rest]
            rest = rem - k_child * slot.multiplicity
            index += self._rank_symbol(slot.symbol, k_child, child) * q[i + 1][rest]
            rem = rest
        return index

    # -- sampling and enumeration -------------------------------------------------------------
    def sample(self, rng: np.random.Generator) -> Derivation:
        """One design drawn uniformly from all :attr:`total` designs."""
        return self.unrank(randbelow(rng, self.total))

    def enumerate(self) -> Iterator[Derivation]:
        """Every design, in rank order."""
        for i in range(self.total):
            yield self.unrank(i)

    def __repr__(self) -> str:
        return f"Counter({self.grammar.name!r}, total={self.total}, max_nodes={self.max_nodes})"


__all__ = ["Counter", "START_RULE", "randbelow"]
