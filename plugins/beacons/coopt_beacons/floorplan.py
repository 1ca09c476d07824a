"""Floor plans in the paper's text format, and the built-in maps shipped with the plugin.

Format (one item per line; ``#`` starts a comment, blank lines are ignored)::

    width height          # extent of the map in file units (map units = file units / 1000)
    nx ny                 # candidate beacon grid
    x1 y1 x2 y2           # one wall segment per further line

A file is parsed completely before a :class:`FloorPlan` is built, so a malformed file raises a
:class:`~coopt_core.errors.ConfigError` naming the line and what was expected, and nothing is
half-loaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from coopt_core.errors import ConfigError, did_you_mean

UNITS_PER_MAP_UNIT = 1000.0
"""File coordinates are divided by this to get map units (the paper's maps are 1 x 0.7 map units)."""

_BORDER_TOL = 1e-9


@dataclass(frozen=True)
class FloorPlan:
    """A floor plan: extent, candidate beacon grid and wall segments.

    Attributes:
        name: Built-in name or file stem.
        width: Width in file units.
        height: Height in file units.
        nx: Candidate grid columns.
        ny: Candidate grid rows.
        walls: ``(W, 4)`` float64 array of segments ``x1 y1 x2 y2`` in file units.
        source: Where the plan was read from.
    """

    name: str
    width: float
    height: float
    nx: int
    ny: int
    walls: np.ndarray
    source: str = ""

    @property
    def extent(self) -> tuple[float, float]:
        """``(width, height)`` in map units."""
        return self.width / UNITS_PER_MAP_UNIT, self.height / UNITS_PER_MAP_UNIT

    @property
    def walls_map(self) -> np.ndarray:
        """All wall segments in map units."""
        return self.walls / UNITS_PER_MAP_UNIT

    @property
    def num_locations(self) -> int:
        """Number of candidate beacon locations ``nx * ny``."""
        return self.nx * self.ny

    def interior_walls(self) -> np.ndarray:
        """Wall segments (map units) that a segment between two interior points can cross.

        Segments lying on the map's bounding box are dropped: beacons and receivers are strictly
        inside the box, so the line between them never crosses the border.
        """
        w = self.walls
        on_border = np.zeros(len(w), dtype=bool)
        for col_a, col_b, bound in ((0, 2, 0.0), (0, 2, self.width), (1, 3, 0.0), (1, 3, self.height)):
            on_border |= (np.abs(w[:, col_a] - bound) <= _BORDER_TOL * max(1.0, bound)) & (
                np.abs(w[:, col_b] - bound) <= _BORDER_TOL * max(1.0, bound)
            )
        return w[~on_border] / UNITS_PER_MAP_UNIT

    def candidate_locations(self) -> np.ndarray:
        """``(nx * ny, 2)`` candidate beacon positions in map units, x-major order.

        An evenly spaced interior grid: ``x = linspace(0, width, nx + 2)[1:-1]``, likewise y.
        Location ``l = i * ny + j`` is column ``i``, row ``j``.
        """
        xs = np.linspace(0.0, self.width, self.nx + 2)[1:-1] / UNITS_PER_MAP_UNIT
        ys = np.linspace(0.0, self.height, self.ny + 2)[1:-1] / UNITS_PER_MAP_UNIT
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        return np.stack([gx.reshape(-1), gy.reshape(-1)], axis=1)

    def test_grid(self, spacing: float = 4.0, offset: float = 1.0) -> tuple[np.ndarray, tuple[int, int]]:
        """The dense evaluation grid: every ``spacing`` file units starting at ``offset``.

        Returns:
            ``(points, (nx, ny))``: ``(nx * ny, 2)`` points in map units, x-major order, and the
            grid shape (250 x 175 for a 1000 x 700 map at the paper's spacing of 4).
        """
        if not spacing > 0:
            raise ConfigError(f"Test grid spacing must be positive; got {spacing!r}.")
        xs = np.arange(offset, self.width, spacing) / UNITS_PER_MAP_UNIT
        ys = np.arange(offset, self.height, spacing) / UNITS_PER_MAP_UNIT
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        return np.stack([gx.reshape(-1), gy.reshape(-1)], axis=1), (len(xs), len(ys))

    def with_grid(self, nx: int, ny: int) -> FloorPlan:
        """A copy with another candidate grid."""
        for label, value in (("nx", nx), ("ny", ny)):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"Candidate grid '{label}' must be a positive integer; got {value!r}.")
        return FloorPlan(self.name, self.width, self.height, int(nx), int(ny), self.walls, self.source)


def _numbers(tokens: list[str], count: int, what: str, where: str) -> list[float]:
    if len(tokens) != count:
        raise ConfigError(
            f"{where}: expected {what} ({count} numbers), found {len(tokens)} value(s): '{' '.join(tokens)}'."
        )
    values = []
    for tok in tokens:
        try:
            value = float(tok)
        except ValueError:
            raise ConfigError(f"{where}: expected {what}; '{tok}' is not a number.") from None
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected {what}; '{tok}' is not a finite number.")
        values.append(value)
    return values


def parse_floorplan(text: str, name: str = "<string>", source: str = "") -> FloorPlan:
    """Parse a floor plan from the text of a map file.

    Args:
        text: File contents.
        name: Name of the plan (used in messages).
        source: Where it came from (used in messages; defaults to ``name``).

    Raises:
        ConfigError: naming the first malformed line and what it should contain.
    """
    src = source or name
    lines = [(i + 1, raw.split("#", 1)[0].split()) for i, raw in enumerate(text.splitlines())]
    lines = [(n, toks) for n, toks in lines if toks]
    if not lines:
        raise ConfigError(f"{src}: the floor plan is empty; expected 'width height' on line 1.")
    n, toks = lines[0]
    width, height = _numbers(toks, 2, "the map size 'width height'", f"{src}:{n}")
    if width <= 0 or height <= 0:
        raise ConfigError(f"{src}:{n}: width and height must be positive; got {width:g} x {height:g}.")
    if len(lines) < 2:
        raise ConfigError(f"{src}: the file ends after line {n}; expected the candidate grid 'nx ny' next.")
    n, toks = lines[1]
    grid = _numbers(toks, 2, "the candidate grid 'nx ny'", f"{src}:{n}")
    if any(g != int(g) or g < 1 for g in grid):
        raise ConfigError(
            f"{src}:{n}: the candidate grid 'nx ny' must be two positive integers; got '{' '.join(toks)}'."
        )
    walls = []
    for n, toks in lines[2:]:
        x1, y1, x2, y2 = _numbers(toks, 4, "a wall segment 'x1 y1 x2 y2'", f"{src}:{n}")
        for label, value, bound in (("x1", x1, width), ("y1", y1, height), ("x2", x2, width), ("y2", y2, height)):
            if value < -1e-9 * bound or value > bound * (1 + 1e-9):
                raise ConfigError(
                    f"{src}:{n}: wall coordinate {label}={value:g} lies outside the map [0, {bound:g}]."
                )
        if x1 == x2 and y1 == y2:
            raise ConfigError(f"{src}:{n}: wall segment has zero length (both ends at {x1:g} {y1:g}).")
        walls.append((x1, y1, x2, y2))
    arr = np.asarray(walls, dtype=np.float64).reshape(-1, 4)
    return FloorPlan(name, width, height, int(grid[0]), int(grid[1]), arr, src)


def builtin_maps() -> list[str]:
    """Names of the floor plans shipped with the plugin."""
    folder = resources.files("coopt_beacons") / "maps"
    return sorted(p.name[:-4] for p in folder.iterdir() if p.name.endswith(".txt"))


def load_floorplan(map_spec: str | Path) -> FloorPlan:
    """Load a built-in floor plan by name, or a map file by path.

    Args:
        map_spec: A built-in name (see :func:`builtin_maps`) or the path of a map file.

    Raises:
        ConfigError: for an unknown name, a missing file or a malformed file.
    """
    spec = str(map_spec)
    names = builtin_maps()
    if spec in names:
        res = resources.files("coopt_beacons") / "maps" / f"{spec}.txt"
        return parse_floorplan(res.read_text(), name=spec, source=f"built-in map '{spec}'")
    path = Path(spec).expanduser()
    if path.is_file():
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"Cannot read floor plan '{path}': {exc}.") from None
        return parse_floorplan(text, name=path.stem, source=str(path))
    listing = ", ".join(f"'{n}'" for n in names)
    raise ConfigError(
        f"Unknown floor plan '{spec}': it is neither a built-in map nor an existing file."
        f"{did_you_mean(spec, names)} Built-in maps: {listing}; or give the path of a map file "
        f"('width height', 'nx ny', then one 'x1 y1 x2 y2' wall per line)."
    )
