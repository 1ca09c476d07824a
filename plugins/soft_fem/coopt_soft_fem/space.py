"""The soft crawler design space: 8 slots, each empty or a PneuNet on one of 3 regulators."""

from __future__ import annotations

from collections.abc import Iterator
from itertools import combinations, product
from typing import Any, ClassVar

import numpy as np

from coopt_core.design_space import Design, FiniteDesignSpace
from coopt_core.errors import ConfigError, InvalidDesignError

N_SLOTS = 8
N_REGULATORS = 3

#: The expert baseline: fore legs in slots 0 and 1 (22.5 deg either side of forward), regulator 1;
#: hind legs in slots 4 and 5, regulator 2.
BASELINE = (1, 1, 0, 0, 2, 2, 0, 0)


def canonical(design: tuple[int, ...]) -> tuple[int, ...]:
    """Relabel regulators in order of first appearance (slot order): one representative per symmetry class."""
    relabel: dict[int, int] = {}
    out = []
    for r in design:
        if r == 0:
            out.append(0)
        else:
            relabel.setdefault(r, len(relabel) + 1)
            out.append(relabel[r])
    return tuple(out)


def all_designs(min_legs: int = 3, max_legs: int = 6) -> list[tuple[int, ...]]:
    """Every design with ``min_legs``..``max_legs`` legs, each on any regulator (41,202 for 3-6)."""
    out = []
    for k in range(min_legs, max_legs + 1):
        for slots in combinations(range(N_SLOTS), k):
            for regs in product(range(1, N_REGULATORS + 1), repeat=k):
                d = [0] * N_SLOTS
                for s, r in zip(slots, regs):
                    d[s] = r
                out.append(tuple(d))
    return out


class SoftCrawlerSpace(FiniteDesignSpace):
    """Designs of the soft crawler (chapter 5).

    A design is a tuple of 8 ints: 0 for an empty slot, else the regulator (1-3) driving the leg in
    that slot (slot k points at 45 k degrees; forward is between slots 0 and 1). With ``symmetry``,
    designs that differ only by a relabeling of the regulators are one design (its canonical form:
    regulators numbered in order of first use), leaving 6,972 of 41,202.

    Args:
        min_legs: Fewest legs.
        max_legs: Most legs.
        symmetry: Identify regulator relabelings.
    """

    kind: ClassVar[str] = "soft_crawler"

    def __init__(self, min_legs: int = 3, max_legs: int = 6, symmetry: bool = True) -> None:
        if not 1 <= int(min_legs) <= int(max_legs) <= N_SLOTS:
            raise ConfigError(
                f"Need 1 <= min_legs <= max_legs <= {N_SLOTS}; got min_legs={min_legs}, max_legs={max_legs}.")
        self.min_legs, self.max_legs, self.symmetry = int(min_legs), int(max_legs), bool(symmetry)
        raw = all_designs(self.min_legs, self.max_legs)
        self.unreduced_size = len(raw)
        self._designs = sorted(set(canonical(d) for d in raw)) if self.symmetry else raw
        self._index = {d: i for i, d in enumerate(self._designs)}

    @property
    def feature_dim(self) -> int:
        return 4 * N_SLOTS

    def _size(self) -> int:
        return len(self._designs)

    def _enumerate(self) -> Iterator[Design]:
        return iter(self._designs)

    def index(self, design: Design) -> int:
        return self._index[self.validate(design)]

    def _sample(self, n: int, rng: np.random.Generator) -> list[Design]:
        return [self._designs[i] for i in rng.integers(0, len(self._designs), size=n)]

    def _default(self) -> Design:
        return BASELINE

    def _validate(self, design: Design) -> Design:
        try:
            d = tuple(int(v) for v in design)
            if any(float(v) != int(v) for v in design):
                raise ValueError
        except (TypeError, ValueError):
            raise InvalidDesignError(
                f"A '{self.name or 'soft_crawler'}' design is {N_SLOTS} integers in 0-{N_REGULATORS} "
                f"(0 = empty slot, r = leg on regulator r); got {design!r}."
            ) from None
        if len(d) != N_SLOTS or any(not 0 <= v <= N_REGULATORS for v in d):
            raise InvalidDesignError(
                f"A '{self.name or 'soft_crawler'}' design is {N_SLOTS} integers in 0-{N_REGULATORS}; got {design!r}."
            )
        legs = sum(v > 0 for v in d)
        if not self.min_legs <= legs <= self.max_legs:
            raise InvalidDesignError(
                f"Design {d} has {legs} legs; '{self.name or 'soft_crawler'}' allows {self.min_legs}-{self.max_legs}."
            )
        return canonical(d) if self.symmetry else d

    def _features(self, design: Design) -> np.ndarray:
        out = np.zeros((N_SLOTS, 4), dtype=np.float32)
        out[np.arange(N_SLOTS), list(design)] = 1.0
        return out.ravel()

    def _to_json(self, design: Design) -> Any:
        return list(design)

    def _from_json(self, data: Any) -> Design:
        return tuple(data)

    def describe(self) -> str:
        extra = f" ({self.unreduced_size:,} before identifying regulator relabelings)" if self.symmetry else ""
        return f"{self.kind} space, {self.size():,} designs{extra}"
