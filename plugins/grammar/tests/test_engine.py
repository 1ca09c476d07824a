"""The grammar engine: counting vs brute force, ranking, uniform sampling, JSON, mirroring, errors."""

from __future__ import annotations

import json
from collections import Counter as Tally

import numpy as np
import pytest
from coopt_grammar import Counter, Derivation, GrammarError, grammar_from_dict, grammar_from_yaml, load_grammar
from coopt_grammar.derivation import from_json, to_json
from coopt_grammar.graph import build_graph
from coopt_grammar.testing import ANCHOR, CHAIN, TINY, brute_force
from scipy.stats import chisquare

from coopt_core.errors import InvalidDesignError


@pytest.mark.parametrize(
    "text,max_nodes",
    [(TINY, None), (TINY, 3), (CHAIN, 5), (CHAIN, 7), (ANCHOR, None)],
)
def test_count_matches_brute_force(text, max_nodes):
    g = grammar_from_yaml(text, "test.yaml")
    c = Counter(g, max_nodes)
    truth = brute_force(g, c.max_nodes)
    assert c.total == len(truth) > 1
    # and the graphs the derivations build are exactly those, without duplicates
    built = {_canon(build_graph(g, d)) for d in c.enumerate()}
    assert len(built) == c.total


def _canon(graph, i=0):
    node = graph.nodes[i]
    kids = sorted(f"{graph.nodes[k].edge}{'~' if graph.nodes[k].reflect else ''}>{_canon(graph, k)}"
                  for k in node.children)
    return f"{node.symbol}({','.join(kids)})"


def test_chain_sizes_follow_closed_form():
    # SPINE of k segments: each of k-1 joints 2 ways; each segment: end/grow/legs (legs add 2 or 4 nodes)
    g = grammar_from_yaml(CHAIN, "chain.yaml")
    c = Counter(g, max_nodes=6)
    # 2 nodes: head-J-seg: 2 designs; 3 nodes: head-J-seg-J-seg: 4
    assert c.by_size[:4] == [0, 0, 2, 4]


def test_rank_unrank_bijection():
    g = grammar_from_yaml(CHAIN, "chain.yaml")
    c = Counter(g, max_nodes=7)
    designs = list(c.enumerate())
    assert len(set(designs)) == c.total
    assert [c.rank(d) for d in designs] == list(range(c.total))
    with pytest.raises(IndexError):
        c.unrank(c.total)


def test_sampling_is_uniform(tiny):
    c = Counter(tiny)
    rng = np.random.default_rng(0)
    n = 8000
    tally = Tally(c.rank(c.sample(rng)) for _ in range(n))
    observed = [tally.get(i, 0) for i in range(c.total)]
    assert chisquare(observed).pvalue > 1e-3
    # the test has power: choosing each rule uniformly (a natural mistake) is rejected
    naive = Tally(c.rank(_naive(tiny, rng)) for _ in range(n))
    assert chisquare([naive.get(i, 0) for i in range(c.total)]).pvalue < 1e-6


def _naive(grammar, rng, rule="__start__"):
    kids = []
    for slot in grammar.slots(rule):
        options = grammar.rules_for[slot.symbol]
        kids.append(_naive(grammar, rng, options[int(rng.integers(len(options)))].name))
    return Derivation(rule, tuple(kids))


def test_hexapod_count_matches_closed_form():
    limb = 2 * 4 * 2 + 2  # two links (2 sizes x 4 joints x 2 sizes) or one link
    body = 2 * 2 * limb  # 2 body links x 2 shoulder joints x (mirrored) limb
    assert Counter(load_grammar("quadruped")).total == body**2 * 4 == 20_736
    assert Counter(load_grammar("hexapod")).total == body**2 * 4 + body**3 * 16 == 5_992_704


def test_every_hexapod_rule_is_reachable():
    g = load_grammar("hexapod")
    rng = np.random.default_rng(3)
    used = set()
    for _ in range(300):  # rule-uniform derivations give every rule probability >= 1/4 per occurrence
        used |= set(_naive(g, rng).preorder())
    assert used == {r.name for r in g.rules}
    c = Counter(g)
    for rule in g.rules:  # and each rule occurs in a positive number of designs
        assert sum(c.rule_poly(rule)) > 0


def test_mirrored_limbs_identical():
    g = load_grammar("hexapod")
    c = Counter(g)
    rng = np.random.default_rng(4)
    for _ in range(50):
        graph = build_graph(g, c.sample(rng))
        twins = [n for n in graph.nodes if n.twin is not None]
        assert twins and len(twins) % 2 == 0
        for n in twins:
            t = graph.nodes[n.twin]
            assert t.twin == n.id and t.symbol == n.symbol and t.edge == n.edge
            assert graph.signature(n.id) == graph.signature(t.id)
        shoulders = [n for n in graph.nodes if n.edge and n.edge.startswith("SHOULDER")]
        assert sum(n.reflect for n in shoulders) == len(shoulders) // 2


def test_json_round_trip_and_errors(tiny):
    c = Counter(tiny)
    for d in c.enumerate():
        data = json.loads(json.dumps(to_json(tiny, d)))
        assert from_json(tiny, data) == d
    with pytest.raises(InvalidDesignError, match="incomplete"):
        from_json(tiny, ["body", "two"])
    with pytest.raises(InvalidDesignError, match="left over"):
        from_json(tiny, ["body", "one", "big", "J:BALL", "big"])
    with pytest.raises(InvalidDesignError, match="Did you mean 'small'"):
        from_json(tiny, ["body", "one", "smal", "J:BALL"])
    with pytest.raises(InvalidDesignError, match="rewrites 'LP'"):
        from_json(tiny, ["body", "big", "one", "J:BALL"])
    with pytest.raises(InvalidDesignError, match="belongs to grammar 'other'"):
        from_json(tiny, {"grammar": "other", "rules": []})


def test_python_definition_equals_yaml(tiny):
    data = {
        "name": "tiny",
        "symbols": {"nonterminal_nodes": ["START", "LIMB", "LP"], "nonterminal_edges": ["J"],
                    "terminal_nodes": ["BODY", "BIG", "SMALL"], "terminal_edges": ["HINGE", "BALL"]},
        "start": "START",
        "rules": [
            {"name": "body", "lhs": "START", "nodes": {"b": "BODY", "l": "LIMB"},
             "edges": [{"from": "b", "to": "l", "symbol": "J", "mirror": True}]},
            {"name": "one", "lhs": "LIMB", "nodes": {"x": "LP"}},
            {"name": "two", "lhs": "LIMB", "nodes": {"x": "LP", "y": "LP"}, "edges": [["x", "J", "y"]]},
            {"name": "big", "lhs": "LP", "nodes": {"x": "BIG"}},
            {"name": "small", "lhs": "LP", "nodes": {"x": "SMALL"}},
            {"lhs": "J", "choices": ["HINGE", "BALL"]},
        ],
    }
    g = grammar_from_dict(data)
    assert [r.name for r in g.rules] == [r.name for r in tiny.rules]
    assert list(Counter(g).enumerate()) == list(Counter(tiny).enumerate())


# -- malformed grammars: each error names the problem, the rule and the file line ------------
def _broken(old: str, new: str) -> str:
    assert old in TINY
    return TINY.replace(old, new)


@pytest.mark.parametrize(
    "text,pattern",
    [
        (_broken("nodes: {x: BIG}}", "nodes: {x: BIGG}}"), r"rule 'big' \(bad.yaml line 13\).*unknown node symbol 'BIGG'.*Did you mean 'BIG'"),  # noqa: E501
        (_broken("symbol: J, mirror", "symbol: JJ, mirror"), r"rule 'body' \(bad.yaml line 10\).*unknown edge symbol 'JJ'"),  # noqa: E501
        (_broken("- {name: small, lhs: LP,", "- {name: small, lhs: SMALL,"), r"rule 'small' \(bad.yaml line 14\).*'SMALL' is a terminal symbol"),  # noqa: E501
        (_broken("  - {name: big, lhs: LP, nodes: {x: BIG}}\n  - {name: small, lhs: LP, nodes: {x: SMALL}}\n",
                 "  - {name: big, lhs: LP, nodes: {x: BIG, y: LP}, edges: [[x, J, y]]}\n"), r"never finish.*'LP' \(rules: rule 'big' \(bad.yaml line 13\)"),  # noqa: E501
        (_broken("  - {name: small, lhs: LP, nodes: {x: SMALL}}\n", "  - {name: small, lhs: LP, nodes: {x: LP}}\n"),
         r"cycle of rules \(rule 'small' \(bad.yaml line 14\)\) rewrites 'LP' into itself"),
        (_broken("  - {lhs: J,", "  - {name: extra, lhs: EXTRA, nodes: {x: BIG}}\n  - {lhs: J,")
         .replace("[START, LIMB, LP]", "[START, LIMB, LP, EXTRA]"), r"unreachable.*rule 'extra' \(bad.yaml line 15\)"),
        (_broken("{name: small,", "{name: big,"), r"rule name 'big' is used twice \(bad.yaml line 13 and bad.yaml line 14\)"),  # noqa: E501
        (_broken("lhs: LIMB, nodes: {x: LP}}", "lhs: LIMB, nodes: {x: LP}, edge: [x]}"), r"'choices' must be"),
        (_broken("edges: [[x, J, y]]", "edges: [[x, J, yy]]"), r"rule 'two'.*names node 'yy'.*Did you mean 'y'"),
        (_broken("start: START", "start: STRAT"), r"start graph.*unknown node symbol 'STRAT'.*Did you mean 'START'"),
        (_broken("rules:", "rulez:"), r"unknown key 'rulez'.*Did you mean 'rules'"),
        (_broken("terminal_edges: [HINGE, BALL]", "terminal_edges: [HINGE, BALL, BIG]"), r"'BIG' is declared twice"),
        (TINY + "  - {name: u1, lhs: J, choices: [J]}\n", r"cycle of rules \(rule 'u1' \(bad.yaml line 16\)\) rewrites 'J' into itself"),  # noqa: E501
        ("name: x\nsymbols: [\n", r"not valid YAML"),
    ],
)
def test_malformed_grammars(text, pattern):
    with pytest.raises(GrammarError, match=pattern):
        grammar_from_yaml(text, "bad.yaml")


def test_recursive_grammar_needs_max_nodes():
    g = grammar_from_yaml(CHAIN, "chain.yaml")
    assert g.is_recursive()
    with pytest.raises(GrammarError, match="infinitely many designs; give 'max_nodes'"):
        Counter(g)


def test_unknown_builtin_grammar():
    with pytest.raises(GrammarError, match="Did you mean 'hexapod'"):
        load_grammar("hexapd")
