"""Reading grammars from YAML files or Python dictionaries.

The format (see ``docs/grammar.md`` and ``coopt_grammar/grammars/hexapod.yaml``)::

    name: tiny
    symbols:
      nonterminal_nodes: [START, LIMB]
      nonterminal_edges: [JOINT]
      terminal_nodes: {BODY: {...attributes...}, LINK: {}}
      terminal_edges: [HINGE, BALL]
    start: START                     # a single node, or {nodes: {...}, edges: [...]}
    rules:
      - name: body
        lhs: START
        nodes: {b: BODY, l: LIMB}    # the first node is the root unless 'root:' says otherwise
        edges:
          - {from: b, to: l, symbol: JOINT, mirror: true}   # or the short form [b, JOINT, l]
      - {name: limb, lhs: LIMB, nodes: {x: LINK}}
      - {lhs: JOINT, choices: [HINGE, BALL]}                # one edge rule per choice

Line numbers come from yaml's node marks (a SafeLoader whose mappings and sequences remember the
line they start on), so every :class:`~coopt_grammar.grammar.GrammarError` names the file line.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from coopt_core.errors import did_you_mean
from coopt_grammar.grammar import (
    Grammar,
    GrammarError,
    Location,
    RhsEdge,
    RhsNode,
    Rule,
    Symbol,
    start_graph,
)


class _LineDict(dict):
    line: int = 0


class _LineList(list):
    line: int = 0


class _LineLoader(yaml.SafeLoader):
    """A SafeLoader whose mappings and sequences carry the 1-based line they start on."""


def _construct_map(loader: _LineLoader, node: yaml.MappingNode) -> _LineDict:
    out = _LineDict(loader.construct_mapping(node, deep=True))
    out.line = node.start_mark.line + 1
    return out


def _construct_seq(loader: _LineLoader, node: yaml.SequenceNode) -> _LineList:
    out = _LineList(loader.construct_sequence(node, deep=True))
    out.line = node.start_mark.line + 1
    return out


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_seq)

BUILTIN_DIR = "grammars"


def builtin_grammars() -> list[str]:
    """Names of the grammars shipped in ``coopt_grammar/grammars/``."""
    root = resources.files("coopt_grammar") / BUILTIN_DIR
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def load_grammar(spec: str | Path | Mapping[str, Any] | Grammar) -> Grammar:
    """Load a grammar from a built-in name, a YAML path, a dict, or pass a :class:`Grammar` through.

    Args:
        spec: ``"hexapod"`` (built-in), ``"path/to/file.yaml"``, ``"pkg://package/dir/file.yaml"``,
            a dictionary in the YAML format, or a grammar.

    Raises:
        GrammarError: If the file does not exist, is not valid YAML, or fails validation.
    """
    if isinstance(spec, Grammar):
        return spec
    if isinstance(spec, Mapping):
        return grammar_from_dict(spec)
    text_spec = str(spec)
    if text_spec.startswith("pkg://"):
        package, _, rel = text_spec[len("pkg://"):].partition("/")
        try:
            res = resources.files(package) / rel
            return grammar_from_yaml(res.read_text(), source=text_spec)
        except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError):
            raise GrammarError(f"Grammar file '{text_spec}' not found (package '{package}', path '{rel}').") from None
    path = Path(text_spec)
    if path.suffix not in (".yaml", ".yml") and not path.exists():
        names = builtin_grammars()
        if text_spec not in names:
            raise GrammarError(
                f"Unknown grammar '{text_spec}'.{did_you_mean(text_spec, names)} Built-in grammars: "
                f"{', '.join(repr(n) for n in names)}; or give a path to a .yaml file."
            )
        res = resources.files("coopt_grammar") / BUILTIN_DIR / f"{text_spec}.yaml"
        return grammar_from_yaml(res.read_text(), source=f"coopt_grammar/grammars/{text_spec}.yaml")
    if not path.is_file():
        raise GrammarError(f"Grammar file '{path}' does not exist.")
    return grammar_from_yaml(path.read_text(), source=str(path))


def grammar_from_yaml(text: str, source: str = "<string>") -> Grammar:
    """Parse and validate a grammar from YAML text.

    Args:
        text: The YAML document.
        source: The file name used in error messages.
    """
    try:
        data = yaml.load(text, Loader=_LineLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise GrammarError(f"Grammar file {source} is not valid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise GrammarError(f"Grammar file {source} must contain a mapping with 'symbols', 'start' and 'rules'.")
    return grammar_from_dict(data, source=source)


def _loc(obj: Any, source: str, fallback: int = 0) -> Location:
    return Location(source, int(getattr(obj, "line", 0) or fallback))


def _check_keys(obj: Mapping[str, Any], allowed: tuple[str, ...], what: str, loc: Location) -> None:
    for key in obj:
        if key not in allowed:
            raise GrammarError(
                f"{what} ({loc}): unknown key '{key}'.{did_you_mean(str(key), allowed)} Valid keys: "
                f"{', '.join(repr(a) for a in allowed)}."
            )


def _symbol_group(value: Any, kind: str, terminal: bool, source: str, loc: Location) -> list[Symbol]:
    if value is None:
        return []
    if isinstance(value, Mapping):
        items = list(value.items())
    elif isinstance(value, list):
        items = [(v, {}) for v in value]
    else:
        raise GrammarError(f"Symbols ({loc}): expected a list of names or a mapping name -> attributes.")
    out = []
    for name, attrs in items:
        if not isinstance(name, str):
            raise GrammarError(f"Symbols ({loc}): symbol names must be strings, got {name!r}.")
        if attrs is not None and not isinstance(attrs, Mapping):
            raise GrammarError(f"Symbols ({loc}): attributes of '{name}' must be a mapping, got {attrs!r}.")
        out.append(Symbol(name, kind, terminal, dict(attrs or {}), _loc(attrs, source, loc.line)))
    return out


def _rhs(obj: Mapping[str, Any], what: str, loc: Location) -> tuple[tuple[RhsNode, ...], tuple[RhsEdge, ...]]:
    nodes_raw = obj.get("nodes")
    if not isinstance(nodes_raw, Mapping) or not nodes_raw:
        raise GrammarError(f"{what} ({loc}): 'nodes' must be a non-empty mapping of local name -> node symbol.")
    nodes = tuple(RhsNode(str(k), str(v)) for k, v in nodes_raw.items())
    edges = []
    for item in obj.get("edges") or []:
        eloc = _loc(item, loc.source, loc.line)
        if isinstance(item, list) and len(item) in (3, 4):
            mirror = len(item) == 4 and item[3] in ("mirror", True)
            if len(item) == 4 and not mirror:
                raise GrammarError(f"{what} ({eloc}): the 4th entry of an edge can only be 'mirror'.")
            edges.append(RhsEdge(str(item[0]), str(item[2]), str(item[1]), mirror, eloc))
        elif isinstance(item, Mapping):
            _check_keys(item, ("from", "to", "symbol", "mirror"), what + " edge", eloc)
            missing = [k for k in ("from", "to", "symbol") if k not in item]
            if missing:
                raise GrammarError(f"{what} ({eloc}): edge is missing {missing}.")
            edges.append(RhsEdge(str(item["from"]), str(item["to"]), str(item["symbol"]), bool(item.get("mirror")),
                                 eloc))
        else:
            raise GrammarError(
                f"{what} ({eloc}): an edge is [from, SYMBOL, to], [from, SYMBOL, to, mirror] or "
                f"{{from:, to:, symbol:, mirror:}}; got {item!r}."
            )
    return nodes, tuple(edges)


def grammar_from_dict(data: Mapping[str, Any], source: str = "<python>") -> Grammar:
    """Build and validate a grammar from a dictionary in the YAML format (see the module docstring)."""
    top = _loc(data, source, 1)
    _check_keys(data, ("name", "description", "definitions", "symbols", "start", "rules"), "Grammar", top)
    name = str(data.get("name", Path(source).stem))
    syms = data.get("symbols")
    if not isinstance(syms, Mapping):
        raise GrammarError(f"Grammar '{name}' ({top}): 'symbols' must be a mapping.")
    sloc = _loc(syms, source, top.line)
    groups = {"nonterminal_nodes": ("node", False), "nonterminal_edges": ("edge", False),
              "terminal_nodes": ("node", True), "terminal_edges": ("edge", True)}
    _check_keys(syms, tuple(groups), "Grammar symbols", sloc)
    symbols: list[Symbol] = []
    for key, (kind, terminal) in groups.items():
        symbols += _symbol_group(syms.get(key), kind, terminal, source, _loc(syms.get(key), source, sloc.line))

    start_raw = data.get("start")
    if isinstance(start_raw, str):
        start = start_graph([RhsNode("start", start_raw)], loc=top)
    elif isinstance(start_raw, Mapping):
        st_loc = _loc(start_raw, source, top.line)
        _check_keys(start_raw, ("nodes", "edges", "root"), "Start graph", st_loc)
        nodes, edges = _rhs(start_raw, "Start graph", st_loc)
        start = Rule("__start__", None, "node", nodes, edges, str(start_raw.get("root", "")), loc=st_loc)
    else:
        raise GrammarError(f"Grammar '{name}' ({top}): 'start' must be a node symbol or a graph {{nodes:, edges:}}.")

    rules: list[Rule] = []
    raw_rules = data.get("rules")
    if not isinstance(raw_rules, list) or not raw_rules:
        raise GrammarError(f"Grammar '{name}' ({top}): 'rules' must be a non-empty list.")
    counter: dict[str, int] = {}
    for item in raw_rules:
        rloc = _loc(item, source, top.line)
        if not isinstance(item, Mapping) or "lhs" not in item:
            raise GrammarError(f"Grammar '{name}' ({rloc}): each rule is a mapping with at least 'lhs'; got {item!r}.")
        lhs = str(item["lhs"])
        what = f"Grammar '{name}', rule for '{lhs}'"
        _check_keys(item, ("name", "lhs", "nodes", "edges", "root", "anchor", "edge", "choices"), what, rloc)
        if "choices" in item or "edge" in item:
            choices = item.get("choices", [item.get("edge")])
            if not isinstance(choices, list) or not choices or "nodes" in item:
                raise GrammarError(f"{what} ({rloc}): 'choices' must be a non-empty list of edge symbols.")
            if "name" in item and len(choices) > 1:
                raise GrammarError(f"{what} ({rloc}): 'name' cannot be combined with several 'choices'.")
            for sym in choices:
                rules.append(Rule(str(item.get("name", f"{lhs}:{sym}")), lhs, "edge", symbol=str(sym), loc=rloc))
        else:
            nodes, edges = _rhs(item, what, rloc)
            counter[lhs] = counter.get(lhs, 0) + 1
            rules.append(Rule(str(item.get("name", f"{lhs}:{counter[lhs]}")), lhs, "node", nodes, edges,
                              str(item.get("root", "")), str(item.get("anchor", "")), loc=rloc))
    return Grammar(name, symbols, rules, start, source=source)
