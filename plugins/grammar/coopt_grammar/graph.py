"""The graph a derivation produces: a tree of terminal nodes joined by terminal edges."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from coopt_grammar.derivation import Derivation
from coopt_grammar.grammar import Grammar, Rule


@dataclass
class GraphNode:
    """A terminal node of a design graph.

    Attributes:
        id: Index in :attr:`DesignGraph.nodes` (creation order, which is depth-first preorder).
        symbol: Terminal node symbol.
        parent: Parent node id (None for the root).
        edge: Terminal symbol of the edge from the parent (None for the root).
        reflect: Whether the edge from the parent is the reflected copy of a mirrored edge.
        children: Child node ids, in order.
        twin: For a node under a mirrored edge, the id of its counterpart on the other side.
    """

    id: int
    symbol: str
    parent: int | None = None
    edge: str | None = None
    reflect: bool = False
    children: list[int] = field(default_factory=list)
    twin: int | None = None


@dataclass
class DesignGraph:
    """The kinematic tree of a design; node 0 is the root."""

    grammar: Grammar
    nodes: list[GraphNode]

    def attrs(self, node: GraphNode) -> dict[str, Any]:
        """Attributes of a node's terminal symbol."""
        return dict(self.grammar.symbols[node.symbol].attrs)

    def edge_attrs(self, node: GraphNode) -> dict[str, Any]:
        """Attributes of the terminal symbol of the edge into ``node``."""
        return dict(self.grammar.symbols[node.edge].attrs) if node.edge else {}

    def dfs(self) -> list[GraphNode]:
        """Nodes in depth-first preorder from the root, children in order."""
        out, stack = [], [0]
        while stack:
            node = self.nodes[stack.pop()]
            out.append(node)
            stack.extend(reversed(node.children))
        return out

    def signature(self, node_id: int = 0) -> str:
        """An ordered canonical string of the subtree at ``node_id`` (``reflect`` ignored)."""
        node = self.nodes[node_id]
        kids = ",".join(f"{self.nodes[c].edge}>{self.signature(c)}" for c in node.children)
        return f"{node.symbol}({kids})"


def build_graph(grammar: Grammar, derivation: Derivation) -> DesignGraph:
    """Materialize the tree of a (validated) derivation, duplicating mirrored subtrees."""
    nodes: list[GraphNode] = []

    def resolve_edge(symbol: str, d: Derivation | None) -> str:
        while not grammar.is_terminal(symbol):
            assert d is not None
            symbol = grammar.rule(d.rule).symbol
            d = d.children[0] if d.children else None
        return symbol

    def expand(rule: Rule, d: Derivation, parent: int | None, edge: str | None, reflect: bool) -> tuple[int, int]:
        """Create the nodes of ``rule``'s RHS under ``parent``; return (root id, anchor id)."""
        slots = grammar.slots(rule)
        node_d = {s.node: c for s, c in zip(slots, d.children) if s.node is not None}
        edge_d = {s.edge: c for s, c in zip(slots, d.children) if s.edge is not None}
        by_parent: dict[str, list[int]] = {}
        for i, e in enumerate(rule.edges):
            by_parent.setdefault(e.parent, []).append(i)
        sym_of = {n.name: n.symbol for n in rule.nodes}
        anchor_id: list[int] = []

        def place(name: str, par: int | None, edge_sym: str | None, refl: bool) -> int:
            sym = sym_of[name]
            if grammar.is_terminal(sym):
                nid = len(nodes)
                nodes.append(GraphNode(nid, sym, par, edge_sym, refl))
                if par is not None:
                    nodes[par].children.append(nid)
                root, anch = nid, nid
            else:
                sub = node_d[name]
                root, anch = expand(grammar.rule(sub.rule), sub, par, edge_sym, refl)
            if name == rule.anchor:
                anchor_id.append(anch)
            for i in by_parent.get(name, []):
                e = rule.edges[i]
                esym = resolve_edge(e.symbol, edge_d.get(i))
                first = len(nodes)
                place(e.child, anch, esym, False)
                if e.mirror:
                    second = len(nodes)
                    place(e.child, anch, esym, True)
                    for k in range(second - first):
                        nodes[first + k].twin = second + k
                        nodes[second + k].twin = first + k
            return root

        root_id = place(rule.root, parent, edge, reflect)
        return root_id, anchor_id[0]

    expand(grammar.start, derivation, None, None, False)
    return DesignGraph(grammar, nodes)
