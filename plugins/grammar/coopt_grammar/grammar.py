"""Context-free graph grammars over kinematic trees.

A grammar has node symbols and edge symbols, each terminal or non-terminal. A *node rule* replaces
one non-terminal node by a small tree (its right-hand side, RHS): the edge that entered the
replaced node now enters the RHS's ``root``, and the edges that left it now leave the RHS's
``anchor`` (the root unless stated). An *edge rule* replaces a non-terminal edge symbol by another
edge symbol. An RHS edge marked ``mirror`` stands for two copies of the edge and of the subtree
below it, one reflected across the parent's x-z plane; the copies share every choice made below
them, so both limbs of a body are identical and count as one design decision.

Because the grammar is context-free, a design is determined by its *derivation tree*: which rule
expanded each non-terminal (see :mod:`coopt_grammar.derivation`). Counting, ranking and uniform
sampling work on these trees (:mod:`coopt_grammar.counting`).

Every check raises :class:`GrammarError` naming the rule and, for grammars read from a file, the
file and line.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from coopt_core.errors import ConfigError, did_you_mean

START_RULE = "__start__"
"""Name of the pseudo-rule whose right-hand side is the grammar's start graph."""


class GrammarError(ConfigError):
    """A malformed grammar (unknown symbol, rule for a terminal, unproductive or unreachable rules, ...)."""


@dataclass(frozen=True)
class Location:
    """Where something was defined: a file (or ``<python>``) and a 1-based line (0 if unknown)."""

    source: str = "<python>"
    line: int = 0

    def __str__(self) -> str:
        return f"{self.source} line {self.line}" if self.line else self.source


@dataclass(frozen=True)
class Symbol:
    """A grammar symbol.

    Attributes:
        name: The symbol's name.
        kind: ``"node"`` or ``"edge"``.
        terminal: Whether no rule rewrites it.
        attrs: Free-form attributes of a terminal (geometry, joint, ...), read by compilers.
        loc: Where it was declared.
    """

    name: str
    kind: str
    terminal: bool
    attrs: Mapping[str, Any] = field(default_factory=dict, compare=False, hash=False)
    loc: Location = field(default_factory=Location, compare=False)


@dataclass(frozen=True)
class RhsNode:
    """A node of a rule's right-hand side: a local name and a node symbol."""

    name: str
    symbol: str


@dataclass(frozen=True)
class RhsEdge:
    """An edge of a rule's right-hand side from ``parent`` to ``child`` (local node names)."""

    parent: str
    child: str
    symbol: str
    mirror: bool = False
    loc: Location = field(default_factory=Location, compare=False)


@dataclass(frozen=True)
class Slot:
    """A non-terminal occurrence in a right-hand side that a derivation must expand.

    Attributes:
        symbol: The non-terminal symbol.
        multiplicity: How many physical copies it has (2 per mirrored edge above it).
        node: The RHS node name (node slots) or None.
        edge: The RHS edge index (edge slots) or None.
    """

    symbol: str
    multiplicity: int
    node: str | None = None
    edge: int | None = None


@dataclass(frozen=True)
class Rule:
    """A node rule (``kind == "node"``) or an edge rule (``kind == "edge"``).

    Attributes:
        name: Unique rule name.
        lhs: The non-terminal it rewrites (None for the start pseudo-rule).
        kind: ``"node"`` or ``"edge"``.
        nodes: RHS nodes (node rules).
        edges: RHS edges (node rules).
        root: RHS node that receives the replaced node's incoming edge.
        anchor: RHS node that receives the replaced node's outgoing edges.
        symbol: The replacement edge symbol (edge rules).
        loc: Where it was defined.
    """

    name: str
    lhs: str | None
    kind: str
    nodes: tuple[RhsNode, ...] = ()
    edges: tuple[RhsEdge, ...] = ()
    root: str = ""
    anchor: str = ""
    symbol: str = ""
    loc: Location = field(default_factory=Location, compare=False)

    def where(self) -> str:
        """``"rule 'x' (file line n)"`` for error messages."""
        label = "the start graph" if self.name == START_RULE else f"rule '{self.name}'"
        return f"{label} ({self.loc})"


class Grammar:
    """A validated context-free graph grammar.

    Args:
        name: The grammar's name.
        symbols: Every symbol (node/edge, terminal/non-terminal).
        rules: The node and edge rules, in a fixed order (the order of designs and of rule logits).
        start: The start graph, given as a node rule with ``lhs=None`` (see :func:`start_graph`).
        source: File the grammar came from, for messages.

    Raises:
        GrammarError: If any check of :meth:`_check` fails.
    """

    def __init__(
        self,
        name: str,
        symbols: Iterable[Symbol],
        rules: Sequence[Rule],
        start: Rule,
        source: str = "<python>",
    ) -> None:
        self.name = str(name)
        self.source = source
        self.symbols: dict[str, Symbol] = {}
        for sym in symbols:
            if sym.name in self.symbols:
                first = self.symbols[sym.name]
                raise GrammarError(
                    f"Grammar '{self.name}': symbol '{sym.name}' is declared twice ({first.loc} and {sym.loc})."
                )
            if sym.kind not in ("node", "edge"):
                raise GrammarError(f"Grammar '{self.name}': symbol '{sym.name}' ({sym.loc}) has kind "
                                   f"'{sym.kind}'; valid kinds: 'node', 'edge'.")
            self.symbols[sym.name] = sym
        self.rules: list[Rule] = list(rules)
        self.start = Rule(START_RULE, None, "node", start.nodes, start.edges, start.root, start.anchor, loc=start.loc)
        self.rule_by_name: dict[str, Rule] = {}
        self._check()
        self.rules_for: dict[str, list[Rule]] = {s: [] for s, sym in self.symbols.items() if not sym.terminal}
        for rule in self.rules:
            self.rules_for[rule.lhs].append(rule)  # type: ignore[index]
        self._slots: dict[str, tuple[Slot, ...]] = {r.name: _slots(r, self.symbols) for r in self.all_rules()}
        self._check_unit_cycles()
        self._check_productive()
        self._check_reachable()

    # -- queries -----------------------------------------------------------------------------
    def all_rules(self) -> list[Rule]:
        """The start pseudo-rule followed by :attr:`rules`."""
        return [self.start, *self.rules]

    def rule(self, name: str) -> Rule:
        """The rule called ``name`` (or the start pseudo-rule for :data:`START_RULE`)."""
        if name == START_RULE:
            return self.start
        try:
            return self.rule_by_name[name]
        except KeyError:
            raise GrammarError(
                f"Grammar '{self.name}' has no rule '{name}'.{did_you_mean(name, self.rule_by_name)}"
            ) from None

    def slots(self, rule: Rule | str) -> tuple[Slot, ...]:
        """The non-terminal occurrences of a rule's RHS, in derivation order (nodes, then edges)."""
        return self._slots[rule if isinstance(rule, str) else rule.name]

    def terminal_nodes(self, rule: Rule) -> int:
        """Number of physical terminal nodes a rule's RHS creates itself (mirrored copies included)."""
        if rule.kind != "node":
            return 0
        mult = _multiplicities(rule)
        return sum(mult[n.name] for n in rule.nodes if self.symbols[n.symbol].terminal)

    def is_terminal(self, symbol: str) -> bool:
        """Whether ``symbol`` is terminal."""
        return self.symbols[symbol].terminal

    def is_recursive(self) -> bool:
        """Whether some non-terminal can derive itself (then the grammar has infinitely many designs)."""
        deps = {s: {sl.symbol for r in rs for sl in self.slots(r)} for s, rs in self.rules_for.items()}
        state: dict[str, int] = {}

        def visit(s: str) -> bool:
            state[s] = 1
            for t in deps.get(s, ()):
                if state.get(t) == 1 or (t not in state and visit(t)):
                    return True
            state[s] = 2
            return False

        return any(s not in state and visit(s) for s in deps)

    def __repr__(self) -> str:
        return f"Grammar({self.name!r}, {len(self.symbols)} symbols, {len(self.rules)} rules)"

    # -- checks ------------------------------------------------------------------------------
    def _unknown(self, rule: Rule, symbol: str, role: str) -> GrammarError:
        return GrammarError(
            f"Grammar '{self.name}', {rule.where()}: unknown {role} symbol '{symbol}'."
            f"{did_you_mean(symbol, self.symbols)} Declare it under 'symbols' or fix the name."
        )

    def _check(self) -> None:
        if not self.start.nodes:
            raise GrammarError(f"Grammar '{self.name}' ({self.source}): the start graph has no nodes.")
        for rule in self.rules:
            if rule.name == START_RULE or not rule.name:
                raise GrammarError(f"Grammar '{self.name}', {rule.where()}: invalid rule name '{rule.name}'.")
            if rule.name in self.rule_by_name:
                raise GrammarError(
                    f"Grammar '{self.name}': rule name '{rule.name}' is used twice "
                    f"({self.rule_by_name[rule.name].loc} and {rule.loc}); rule names must be unique."
                )
            self.rule_by_name[rule.name] = rule
            if rule.lhs not in self.symbols:
                raise self._unknown(rule, str(rule.lhs), "left-hand side")
            lhs = self.symbols[rule.lhs]
            if lhs.terminal:
                raise GrammarError(
                    f"Grammar '{self.name}', {rule.where()}: '{rule.lhs}' is a terminal symbol and cannot have "
                    f"a rule (declared terminal at {lhs.loc}). Declare it non-terminal or remove the rule."
                )
            if rule.kind not in ("node", "edge"):
                raise GrammarError(f"Grammar '{self.name}', {rule.where()}: kind must be 'node' or 'edge'.")
            if lhs.kind != rule.kind:
                raise GrammarError(
                    f"Grammar '{self.name}', {rule.where()}: '{rule.lhs}' is an {lhs.kind} symbol, so its "
                    f"rule must rewrite it into {'a tree' if lhs.kind == 'node' else 'an edge symbol'}."
                )
            if rule.kind == "edge":
                if rule.symbol not in self.symbols:
                    raise self._unknown(rule, rule.symbol, "edge")
                if self.symbols[rule.symbol].kind != "edge":
                    raise GrammarError(
                        f"Grammar '{self.name}', {rule.where()}: edge rule rewrites '{rule.lhs}' into "
                        f"'{rule.symbol}', which is a node symbol."
                    )
        self.start = self._check_rhs(self.start)
        self.rules = [self._check_rhs(r) if r.kind == "node" else r for r in self.rules]
        self.rule_by_name = {r.name: r for r in self.rules}

    def _check_rhs(self, rule: Rule) -> Rule:
        names = [n.name for n in rule.nodes]
        if not names:
            raise GrammarError(f"Grammar '{self.name}', {rule.where()}: the right-hand side has no nodes.")
        for n in rule.nodes:
            if names.count(n.name) > 1:
                raise GrammarError(f"Grammar '{self.name}', {rule.where()}: node name '{n.name}' is used twice.")
            if n.symbol not in self.symbols:
                raise self._unknown(rule, n.symbol, "node")
            if self.symbols[n.symbol].kind != "node":
                raise GrammarError(
                    f"Grammar '{self.name}', {rule.where()}: '{n.symbol}' is an edge symbol but is used as "
                    f"node '{n.name}'."
                )
        parents: dict[str, str] = {}
        for e in rule.edges:
            for end in (e.parent, e.child):
                if end not in names:
                    raise GrammarError(
                        f"Grammar '{self.name}', {rule.where()}: edge {e.parent} -> {e.child} ({e.loc}) names "
                        f"node '{end}', which is not in the rule.{did_you_mean(end, names)} Nodes: {names}."
                    )
            if e.symbol not in self.symbols:
                raise self._unknown(rule, e.symbol, "edge")
            if self.symbols[e.symbol].kind != "edge":
                raise GrammarError(
                    f"Grammar '{self.name}', {rule.where()}: '{e.symbol}' is a node symbol but labels edge "
                    f"{e.parent} -> {e.child}."
                )
            if e.child in parents:
                raise GrammarError(
                    f"Grammar '{self.name}', {rule.where()}: node '{e.child}' has two parents "
                    f"('{parents[e.child]}' and '{e.parent}'); a right-hand side must be a tree."
                )
            parents[e.child] = e.parent
        root = rule.root or names[0]
        for special, label in ((root, "root"), (rule.anchor or root, "anchor")):
            if special not in names:
                raise GrammarError(
                    f"Grammar '{self.name}', {rule.where()}: {label} '{special}' is not a node of the rule."
                    f"{did_you_mean(special, names)}"
                )
        if root in parents:
            raise GrammarError(f"Grammar '{self.name}', {rule.where()}: root '{root}' must not have a parent edge.")
        for n in names:
            seen, cur = {n}, n
            while cur in parents:
                cur = parents[cur]
                if cur in seen:
                    raise GrammarError(f"Grammar '{self.name}', {rule.where()}: the edges form a cycle through '{n}'.")
                seen.add(cur)
            if cur != root:
                raise GrammarError(
                    f"Grammar '{self.name}', {rule.where()}: node '{n}' is not connected to root '{root}'; "
                    "a right-hand side must be one tree."
                )
        return dataclasses.replace(rule, root=root, anchor=rule.anchor or root)

    def _check_unit_cycles(self) -> None:
        # A -> B -> A with nothing else created would derive one graph in infinitely many ways.
        unit: dict[str, list[tuple[Rule, str]]] = {}
        for r in self.rules:
            slots = self.slots(r)
            if self.terminal_nodes(r) == 0 and len(slots) == 1 and (r.kind == "edge" or len(r.nodes) == 1):
                unit.setdefault(str(r.lhs), []).append((r, slots[0].symbol))
        state: dict[str, int] = {}
        path: list[Rule] = []

        def visit(sym: str) -> None:
            state[sym] = 1
            for rule, nxt in unit.get(sym, []):
                path.append(rule)
                if state.get(nxt) == 1:
                    cyc = list(path)
                    first = next(i for i, r in enumerate(cyc) if r.lhs == nxt)
                    raise GrammarError(
                        f"Grammar '{self.name}': a cycle of rules ({', '.join(r.where() for r in cyc[first:])}) "
                        f"rewrites '{nxt}' into itself without adding anything, so one design would have "
                        "infinitely many derivations. Remove one of these rules."
                    )
                if nxt not in state:
                    visit(nxt)
                path.pop()
            state[sym] = 2

        for sym in unit:
            if sym not in state:
                visit(sym)

    def _check_productive(self) -> None:
        productive: set[str] = {s for s, sym in self.symbols.items() if sym.terminal}
        changed = True
        while changed:
            changed = False
            for r in self.rules:
                if r.lhs not in productive and all(sl.symbol in productive for sl in self.slots(r)):
                    productive.add(r.lhs)  # type: ignore[arg-type]
                    changed = True
        dead = [s for s in self.rules_for if s not in productive]
        if dead:
            details = []
            for s in dead:
                rules = self.rules_for[s]
                if not rules:
                    details.append(f"'{s}' ({self.symbols[s].loc}) has no rule")
                else:
                    details.append(f"'{s}' (rules: {', '.join(r.where() for r in rules)})")
            raise GrammarError(
                f"Grammar '{self.name}': non-terminal(s) that can never finish, i.e. no sequence of rules turns "
                f"them into terminals: {'; '.join(details)}. Add a rule that ends in terminals."
            )
        # the start graph must be finishable too (it is, if every symbol is productive)

    def _check_reachable(self) -> None:
        reach: set[str] = set()
        todo = [sl.symbol for sl in self.slots(self.start)]
        while todo:
            s = todo.pop()
            if s in reach:
                continue
            reach.add(s)
            for r in self.rules_for.get(s, []):
                todo.extend(sl.symbol for sl in self.slots(r))
        unreachable = [r for r in self.rules if r.lhs not in reach]
        if unreachable:
            raise GrammarError(
                f"Grammar '{self.name}': unreachable rule(s) — their left-hand side never appears in a graph "
                f"derived from the start graph: {', '.join(f'{r.where()} for {r.lhs!r}' for r in unreachable)}."
            )


def _multiplicities(rule: Rule) -> dict[str, int]:
    """Physical copies of each RHS node: 2 per mirrored edge between it and the root."""
    parent = {e.child: e for e in rule.edges}
    out: dict[str, int] = {}
    for n in rule.nodes:
        m, cur, hops = 1, n.name, 0
        while cur in parent and hops <= len(rule.nodes):
            m *= 2 if parent[cur].mirror else 1
            cur, hops = parent[cur].parent, hops + 1
        out[n.name] = m
    return out


def _slots(rule: Rule, symbols: Mapping[str, Symbol]) -> tuple[Slot, ...]:
    if rule.kind == "edge":
        return (Slot(rule.symbol, 1),) if not symbols[rule.symbol].terminal else ()
    mult = _multiplicities(rule)
    child_mult = {e.child: mult[e.child] for e in rule.edges}
    out = [Slot(n.symbol, mult[n.name], node=n.name) for n in rule.nodes if not symbols[n.symbol].terminal]
    out += [
        Slot(e.symbol, child_mult[e.child], edge=i)
        for i, e in enumerate(rule.edges)
        if not symbols[e.symbol].terminal
    ]
    return tuple(out)


def start_graph(nodes: Sequence[RhsNode], edges: Sequence[RhsEdge] = (), loc: Location | None = None) -> Rule:
    """Build the start graph (a node rule without left-hand side) for :class:`Grammar`."""
    return Rule(START_RULE, None, "node", tuple(nodes), tuple(edges), loc=loc or Location())
