"""Design spaces whose designs are the derivations of a graph grammar."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from coopt_core.design_space import Design, FiniteDesignSpace
from coopt_core.errors import InvalidDesignError
from coopt_grammar import derivation as deriv
from coopt_grammar.counting import Counter
from coopt_grammar.derivation import Derivation
from coopt_grammar.grammar import START_RULE, Grammar, Rule
from coopt_grammar.graph import DesignGraph, build_graph
from coopt_grammar.loader import load_grammar


class GrammarDesignSpace(FiniteDesignSpace):
    """All designs a context-free graph grammar generates (within ``max_nodes``).

    Designs are :class:`~coopt_grammar.derivation.Derivation` trees; ``sample`` is exactly uniform
    over them, ``size`` is their exact number (dynamic programming, no enumeration), ``index`` is
    the design's rank. Features are how often each rule is used (one value per rule, divided by the
    largest count), followed by the preorder rule sequence coded as ``(rule index + 1) / rules``
    and zero-padded to the longest derivation, so :meth:`decode_features` recovers the design
    exactly (morphology-aware controllers rebuild the robot from the features).

    Args:
        grammar: A built-in grammar name (``"hexapod"``), a YAML path, ``pkg://package/file.yaml``,
            a dict in the YAML format, or a :class:`~coopt_grammar.grammar.Grammar`.
        max_nodes: Largest design (graph nodes); required for recursive grammars.
        default: The default design as preorder rule names; the first design when omitted.
    """

    kind: ClassVar[str] = "graph"

    def __init__(
        self,
        grammar: str | Path | Mapping[str, Any] | Grammar = "hexapod",
        max_nodes: int | None = None,
        default: Sequence[str] | None = None,
    ) -> None:
        self.grammar = load_grammar(grammar)
        self.counter = Counter(self.grammar, max_nodes)
        self._default_design = (
            deriv.parse_preorder(self.grammar, list(default)) if default else self.counter.unrank(0)
        )
        self._rule_index = {r.name: i for i, r in enumerate(self.grammar.rules)}
        self.max_rules = int(self.counter.max_weight(lambda r: r.name != START_RULE, per_copy=False))

    # -- DesignSpace -------------------------------------------------------------------------
    @property
    def feature_dim(self) -> int:
        return len(self.grammar.rules) + self.max_rules

    def _sample(self, n: int, rng: np.random.Generator) -> list[Design]:
        return [self.counter.sample(rng) for _ in range(n)]

    def _default(self) -> Design:
        return self._default_design

    def _validate(self, design: Design) -> Design:
        d = deriv.check_derivation(self.grammar, design)
        size = self.counter.size(d)
        if size > self.counter.max_nodes:
            raise InvalidDesignError(
                f"Design of '{self.name or self.grammar.name}' has {size} nodes; this space allows at most "
                f"{self.counter.max_nodes} (max_nodes)."
            )
        return d

    def _features(self, design: Design) -> np.ndarray:
        n = len(self.grammar.rules)
        out = np.zeros(self.feature_dim, dtype=np.float32)
        for rule, count in design.rule_counts().items():
            out[self._rule_index[rule]] = count / self.max_rules
        for k, rule in enumerate(design.preorder()):
            out[n + k] = (self._rule_index[rule] + 1) / n
        return out

    def decode_features(self, features: np.ndarray) -> Derivation:
        """The design whose :meth:`features` are ``features`` (inverse of the preorder code)."""
        n = len(self.grammar.rules)
        code = np.rint(np.asarray(features, dtype=np.float64).reshape(-1)[n:] * n).astype(int)
        names = [self.grammar.rules[c - 1].name for c in code if c > 0]
        return self.validate(names)

    def _to_json(self, design: Design) -> Any:
        return deriv.to_json(self.grammar, design)

    def _from_json(self, data: Any) -> Design:
        return deriv.from_json(self.grammar, data)

    def _size(self) -> int:
        return self.counter.total

    def _enumerate(self) -> Iterator[Design]:
        return self.counter.enumerate()

    def index(self, design: Design) -> int:
        """Rank of ``design`` among all designs (exact, without enumerating)."""
        return self.counter.rank(self.validate(design))

    def design_at(self, index: int) -> Derivation:
        """The design of rank ``index`` (inverse of :meth:`index`)."""
        return self.counter.unrank(int(index))

    def count(self) -> int:
        """Exact number of designs (same as :meth:`size`)."""
        return self.counter.total

    def describe(self) -> str:
        n = self.count()
        return (f"{self.kind} space, {n:,} design{'s' if n != 1 else ''} of grammar '{self.grammar.name}' "
                f"({len(self.grammar.rules)} rules, at most {self.counter.max_nodes} nodes)")

    # -- grammar views -----------------------------------------------------------------------
    def graph(self, design: Design) -> DesignGraph:
        """The kinematic tree of a design."""
        return build_graph(self.grammar, self.validate(design))


class ArticulatedGrammarSpace(GrammarDesignSpace):
    """A grammar whose terminals are links and joints, compiled to rigid-body robots.

    Designs compile to :class:`coopt_robot.description.RobotDescription` (:meth:`robot`), which the
    MuJoCo and PyBullet simulators run; :meth:`mjcf` exports any design.

    Args:
        grammar: See :class:`GrammarDesignSpace`; terminals need the attributes described in
            :mod:`coopt_grammar.articulated`.
        max_nodes: See :class:`GrammarDesignSpace`.
        default: See :class:`GrammarDesignSpace`.
        density: Link density (kg/m^3).
        friction: Sliding friction of the links.
        min_height: Torso height below which a robot has fallen (m).
    """

    kind: ClassVar[str] = "articulated"

    def __init__(
        self,
        grammar: str | Path | Mapping[str, Any] | Grammar = "hexapod",
        max_nodes: int | None = None,
        default: Sequence[str] | None = None,
        density: float = 1000.0,
        friction: float = 1.5,
        min_height: float = 0.08,
    ) -> None:
        super().__init__(grammar, max_nodes, default)
        self.density = float(density)
        self.friction = float(friction)
        self.min_height = float(min_height)

    def robot(self, design: Design) -> Any:
        """The design's :class:`~coopt_robot.description.RobotDescription`."""
        from coopt_grammar.articulated import compile_robot

        d = self.validate(design)
        return compile_robot(
            build_graph(self.grammar, d), name=f"{self.grammar.name}_{self.counter.rank(d)}",
            density=self.density, friction=self.friction, min_height=self.min_height,
            metadata={"grammar": self.grammar.name, "rules": d.preorder()},
        )

    description = robot
    to_robot = robot  # the name coopt_robot's simulators call (coopt_robot.spaces.robot_of)

    def hinges(self, rule: Rule) -> int:
        """Hinges (actuated joints) a rule creates itself, mirrored copies included."""
        g = self.grammar
        def count(symbol: str) -> int:
            return len(g.symbols[symbol].attrs.get("hinges") or [])
        if rule.kind == "edge":
            return count(rule.symbol) if g.is_terminal(rule.symbol) else 0
        from coopt_grammar.grammar import _multiplicities

        mult = _multiplicities(rule)
        return sum(count(e.symbol) * mult[e.child] for e in rule.edges if g.is_terminal(e.symbol))

    def padded_sizes(self, torso_dim: int = 8) -> tuple[int, int]:
        """Upper bounds ``(observation size, action size)`` over all designs for locomotion tasks.

        The observation of :mod:`coopt_robot.locomotion` is ``torso_dim`` entries, two per actuated
        joint and one per foot; feet are bounded by the terminal nodes created without children.
        Padding every batch to these sizes lets one policy see any mix of designs.
        """
        g = self.grammar

        def leaves(rule: Rule) -> int:
            if rule.kind != "node":
                return 0
            from coopt_grammar.grammar import _multiplicities

            mult = _multiplicities(rule)
            parents = {e.parent for e in rule.edges}
            return sum(mult[n.name] for n in rule.nodes if g.is_terminal(n.symbol) and n.name not in parents)

        act = self.max_actuators()
        return torso_dim + 2 * act + int(self.counter.max_weight(leaves)), act

    def max_actuators(self) -> int:
        """Largest number of actuated joints of any design (exact, by dynamic programming)."""
        if not hasattr(self, "_max_act"):
            self._max_act = int(self.counter.max_weight(self.hinges))
        return self._max_act

    def mjcf(self, design: Design, terrain: Any = None) -> str:
        """MJCF XML of a design standing on ``terrain`` (a level plane by default)."""
        return self.robot(design).to_mjcf(terrain=terrain)


HEXAPOD_DEFAULT = (
    ["hexapod"]
    + ["small_body", "two_link_limb", "big_limb", "second_limb", "big_limb", "LIMB_JOINT:LIMB_KNEE_JOINT",
       "SHOULDER_JOINT:SHOULDER_YAW_JOINT"] * 3
    + ["BODY_JOINT:BODY_SPHERE_JOINT"] * 2
)
"""A hexapod of three small body links joined by ball joints (the body of the thesis's best Flat
design); its two-link knee legs with yaw shoulders are our choice (the thesis does not list them)."""

QUADRUPED_DEFAULT = (
    ["quadruped"]
    + ["big_body", "two_link_limb", "big_limb", "second_limb", "big_limb", "LIMB_JOINT:LIMB_KNEE_JOINT",
       "SHOULDER_JOINT:SHOULDER_YAW_JOINT"] * 2
    + ["BODY_JOINT:BODY_SPHERE_JOINT"]
)
"""A quadruped of two big body links joined by a ball joint, with two-link knee legs."""


class HexapodGrammarSpace(ArticulatedGrammarSpace):
    """The N-LIMB hexapod grammar: 5,992,704 quadrupeds and hexapods (see :class:`ArticulatedGrammarSpace`)."""

    def __init__(
        self,
        grammar: str | Path | Mapping[str, Any] | Grammar = "hexapod",
        max_nodes: int | None = None,
        default: Sequence[str] | None = tuple(HEXAPOD_DEFAULT),
        density: float = 1000.0,
        friction: float = 1.5,
        min_height: float = 0.08,
    ) -> None:
        super().__init__(grammar, max_nodes, default, density, friction, min_height)


class QuadrupedGrammarSpace(ArticulatedGrammarSpace):
    """The N-LIMB quadruped grammar: 20,736 quadrupeds (see :class:`ArticulatedGrammarSpace`)."""

    def __init__(
        self,
        grammar: str | Path | Mapping[str, Any] | Grammar = "quadruped",
        max_nodes: int | None = None,
        default: Sequence[str] | None = tuple(QUADRUPED_DEFAULT),
        density: float = 1000.0,
        friction: float = 1.5,
        min_height: float = 0.08,
    ) -> None:
        super().__init__(grammar, max_nodes, default, density, friction, min_height)
