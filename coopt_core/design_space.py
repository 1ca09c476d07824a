"""Design spaces: the sets of physical designs that coopt optimizes over.

Public methods validate their input and then call a small abstract ``_method`` that subclasses
implement (the pattern of dm_control's composer). A design is whatever value the space chooses
(a float vector, an allocation array, a grammar derivation, a tuple); the space alone knows how to
check, encode and serialize it.
"""

from __future__ import annotations

import abc
import json
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from coopt_core.errors import ConfigError, InvalidDesignError, did_you_mean, shown

Design = Any
"""A design produced by a :class:`DesignSpace`; its type is the space's business."""


class DesignSpace(abc.ABC):
    """A set of designs.

    Attributes:
        kind: The kind of design this space produces (e.g. ``"continuous"``, ``"beacon_allocation"``,
            ``"articulated"``). Simulators declare which kinds they accept.
        name: The registered name of the space (set by the registry).
    """

    kind: ClassVar[str] = ""
    name: str = ""

    # -- public API -------------------------------------------------------------------------
    def sample(self, n: int, rng: np.random.Generator) -> list[Design]:
        """Draw ``n`` designs (the space's own reference distribution, uniform where defined).

        Args:
            n: Number of designs, at least 1.
            rng: Source of randomness; the only one used, so runs are reproducible.

        Returns:
            A list of ``n`` valid designs.
        """
        if int(n) < 1:
            raise InvalidDesignError(f"Cannot sample n={n} designs from '{self.name}': n must be >= 1.")
        return [self.validate(d) for d in self._sample(int(n), rng)]

    def default(self) -> Design:
        """Return the space's default design (e.g. the published robot)."""
        return self.validate(self._default())

    def validate(self, design: Design) -> Design:
        """Check a design and return it in canonical form.

        Raises:
            InvalidDesignError: naming the bad field and its allowed range.
        """
        return self._validate(design)

    def features(self, design: Design) -> np.ndarray:
        """Encode a design as a float32 vector of length :attr:`feature_dim` for a controller."""
        feats = np.asarray(self._features(self.validate(design)), dtype=np.float32).reshape(-1)
        if feats.shape[0] != self.feature_dim:
            raise RuntimeError(
                f"{type(self).__name__}._features returned {feats.shape[0]} values, "
                f"feature_dim is {self.feature_dim}"
            )
        return feats

    @property
    @abc.abstractmethod
    def feature_dim(self) -> int:
        """Length of :meth:`features`."""

    def to_json(self, design: Design) -> Any:
        """Serialize a design to a JSON-compatible value."""
        data = self._to_json(self.validate(design))
        json.dumps(data)  # fail here, not when a run directory is written
        return data

    def from_json(self, data: Any) -> Design:
        """Inverse of :meth:`to_json`; the result is validated."""
        try:
            design = self._from_json(data)
        except InvalidDesignError:
            raise
        except (TypeError, ValueError, KeyError, IndexError) as exc:
            raise InvalidDesignError(f"Cannot read a '{self.name}' design from {data!r}: {exc}") from None
        return self.validate(design)

    def read_design(self, spec: Any) -> Design:
        """A design given in a config: JSON data as :meth:`to_json` writes it, or the path of a JSON file.

        A file may hold the design itself or a run's ``designs/best.json`` (whose ``design`` is read), so
        ``algorithm.design=runs/.../designs/best.json`` trains the design another run found.

        Raises:
            ConfigError: A path (a string ending in ``.json``, or an existing file) that cannot be read.
            InvalidDesignError: Data that is not a design of this space.
        """
        if isinstance(spec, str) and (spec.endswith(".json") or Path(spec).expanduser().is_file()):
            path = Path(spec).expanduser()
            try:
                data: Any = json.loads(path.read_text())
            except FileNotFoundError:
                raise ConfigError(f"The design file '{path}' does not exist; give the path of a JSON file (e.g. a "
                                  f"run's designs/best.json) or the design itself as JSON.") from None
            except (OSError, ValueError) as exc:
                raise ConfigError(f"Cannot read the design file '{path}': {exc}.") from None
            if isinstance(data, dict) and "design" in data and "space" in data:
                if data["space"] != self.name:
                    raise ConfigError(f"The design file '{path}' holds a '{data['space']}' design; this run's space "
                                      f"is '{self.name}'.")
                data = data["design"]
            return self.from_json(data)
        return self.from_json(spec)

    def size(self) -> int | None:
        """Number of designs if the space is finite, else None."""
        return None

    @property
    def is_finite(self) -> bool:
        """Whether :meth:`size` is a number and :meth:`enumerate` works."""
        return self.size() is not None

    def enumerate(self) -> Iterator[Design]:
        """Iterate over every design of a finite space, in a fixed order."""
        if not self.is_finite:
            raise TypeError(f"Design space '{self.name}' is not finite and cannot be enumerated.")
        return self._enumerate()

    def describe(self) -> str:
        """A one-line human description (kind, size or dimension)."""
        size = self.size()
        extent = f"{size:,} designs" if size is not None else f"{self.feature_dim} features"
        return f"{self.kind} space, {extent}"

    # -- to implement -----------------------------------------------------------------------
    @abc.abstractmethod
    def _sample(self, n: int, rng: np.random.Generator) -> list[Design]: ...

    @abc.abstractmethod
    def _default(self) -> Design: ...

    @abc.abstractmethod
    def _validate(self, design: Design) -> Design: ...

    @abc.abstractmethod
    def _features(self, design: Design) -> np.ndarray: ...

    @abc.abstractmethod
    def _to_json(self, design: Design) -> Any: ...

    @abc.abstractmethod
    def _from_json(self, data: Any) -> Design: ...

    def _enumerate(self) -> Iterator[Design]:
        raise NotImplementedError


class BoxDesignSpace(DesignSpace):
    """A continuous design space: a vector of named parameters, each within ``[low, high]``.

    Designs are float64 numpy arrays. Features are the parameters scaled to ``[-1, 1]``.

    Args:
        names: Parameter names, used in error messages and plots.
        low: Lower bounds.
        high: Upper bounds.
        default: The default design; the box centre when omitted.
    """

    kind: ClassVar[str] = "continuous"

    def __init__(
        self,
        names: Sequence[str],
        low: Sequence[float],
        high: Sequence[float],
        default: Sequence[float] | None = None,
    ) -> None:
        self.names = [str(n) for n in names]
        self.low = np.asarray(low, dtype=np.float64).reshape(-1)
        self.high = np.asarray(high, dtype=np.float64).reshape(-1)
        if not (len(self.names) == self.low.size == self.high.size):
            raise ValueError("names, low and high must have the same length")
        if np.any(self.high <= self.low):
            bad = int(np.argmax(self.high <= self.low))
            raise ValueError(f"bound of '{self.names[bad]}': high must exceed low")
        self._default_design = (
            (self.low + self.high) / 2 if default is None else np.asarray(default, dtype=np.float64)
        )

    @property
    def dim(self) -> int:
        """Number of parameters."""
        return int(self.low.size)

    @property
    def feature_dim(self) -> int:
        return self.dim

    def _sample(self, n: int, rng: np.random.Generator) -> list[Design]:
        return list(rng.uniform(self.low, self.high, size=(n, self.dim)))

    def _default(self) -> Design:
        return self._default_design.copy()

    def _validate(self, design: Design) -> Design:
        try:
            arr = np.asarray(design, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise InvalidDesignError(
                f"A '{self.name}' design must be {self.dim} numbers ({', '.join(self.names)}); got {design!r}."
            ) from None
        if arr.size != self.dim:
            raise InvalidDesignError(
                f"A '{self.name}' design has {self.dim} parameters ({', '.join(self.names)}); got {arr.size}."
            )
        for i, value in enumerate(arr):
            if not math.isfinite(value) or not (self.low[i] <= value <= self.high[i]):
                raise InvalidDesignError(
                    f"Design parameter '{self.names[i]}' of '{self.name}' is {shown(value)}; "
                    f"allowed range is [{self.low[i]:g}, {self.high[i]:g}]."
                )
        return arr

    def _features(self, design: Design) -> np.ndarray:
        return 2.0 * (design - self.low) / (self.high - self.low) - 1.0

    def _to_json(self, design: Design) -> Any:
        return {n: float(v) for n, v in zip(self.names, design)}

    def _from_json(self, data: Any) -> Design:
        if isinstance(data, dict):
            unknown = [str(k) for k in data if k not in self.names]
            if unknown:
                raise InvalidDesignError(
                    f"'{self.name}' designs have no parameter '{unknown[0]}'.{did_you_mean(unknown[0], self.names)} "
                    f"Its parameters: {', '.join(self.names)}."
                )
            missing = [n for n in self.names if n not in data]
            if missing:
                raise InvalidDesignError(f"'{self.name}' design is missing parameters {missing}.")
            return np.array([float(data[n]) for n in self.names])
        return np.asarray(data, dtype=np.float64)


class FiniteDesignSpace(DesignSpace):
    """A design space with finitely many designs; subclasses implement ``_size`` and ``_enumerate``.

    ``index`` maps a design to its position in :meth:`enumerate` (used by tabular distributions).
    """

    def size(self) -> int | None:
        return self._size()

    @abc.abstractmethod
    def _size(self) -> int: ...

    @abc.abstractmethod
    def _enumerate(self) -> Iterator[Design]: ...

    def index(self, design: Design) -> int:
        """Position of ``design`` in :meth:`enumerate`."""
        key = json.dumps(self.to_json(design), sort_keys=True)
        if not hasattr(self, "_index_cache"):
            self._index_cache = {
                json.dumps(self._to_json(d), sort_keys=True): i for i, d in enumerate(self._enumerate())
            }
        return self._index_cache[key]
