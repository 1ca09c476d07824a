"""Ground models shared by all rigid-body simulators: planes (level or inclined) and height fields.

A :class:`Terrain` is engine-neutral; ``coopt_robot.mjcf`` and the PyBullet simulator compile it.
Heights are in metres; the nominal ground (``nominal_height``) is the plane the robot starts on,
against which torso heights are measured by locomotion tasks (for height fields it is ``z = 0``,
so falling into a gap lowers the measured height).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from coopt_core.errors import ConfigError, unknown_name

TERRAINS = ("level", "incline", "flat_field", "gaps", "walls")
SEEDED_TERRAINS = ("gaps", "walls")
"""Terrains whose obstacles are drawn from a seed (and so can be resampled)."""


@dataclass(frozen=True, eq=False)
class Terrain:
    """The ground.

    Attributes:
        kind: ``"plane"`` or ``"heightfield"``.
        name: Name it was made from (``"level"``, ``"incline"``, ``"gaps"``, ...).
        slope: Plane inclination in radians, uphill towards +x.
        heights: Height field ``(nx, ny)`` (index 0 along x), metres.
        resolution: Horizontal cell size of the height field.
        origin: World ``(x, y)`` of ``heights[0, 0]``.
        friction: Ground sliding friction.
        seed: Seed the obstacles were drawn with (height fields).
    """

    kind: str = "plane"
    name: str = "level"
    slope: float = 0.0
    heights: np.ndarray | None = field(default=None, repr=False)
    resolution: float = 0.1
    origin: tuple[float, float] = (0.0, 0.0)
    friction: float = 0.8
    seed: int | None = None

    @cached_property
    def key(self) -> tuple:
        """A hashable key equal for identical terrains (used to cache compiled models)."""
        digest = None
        if self.heights is not None:
            digest = hashlib.sha1(np.ascontiguousarray(self.heights).tobytes()).hexdigest()
        return (self.kind, self.name, self.slope, self.resolution, self.origin, self.friction, digest)

    @property
    def extent(self) -> tuple[float, float]:
        """Size ``(lx, ly)`` of a height field in metres."""
        assert self.heights is not None
        nx, ny = self.heights.shape
        return (nx - 1) * self.resolution, (ny - 1) * self.resolution

    @property
    def center(self) -> tuple[float, float]:
        """World ``(x, y)`` of the height field's centre."""
        lx, ly = self.extent
        return self.origin[0] + lx / 2, self.origin[1] + ly / 2

    def mujoco_hfield(self) -> tuple[np.ndarray, float, float]:
        """The height field as MuJoCo stores it: elevations in [0, 1] ``(ny, nx)`` (rows along y),
        the base height ``lo`` and the vertical ``span`` they scale to (at least 1 mm)."""
        assert self.heights is not None
        h = self.heights
        lo = float(h.min())
        span = max(float(h.max()) - lo, 1e-3)
        return ((h - lo) / span).T, lo, span

    def nominal_height(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Height of the nominal ground plane at ``(x, y)`` (vectorised)."""
        x = np.asarray(x, dtype=np.float64)
        if self.kind == "plane":
            return x * math.tan(self.slope)
        return np.zeros_like(x)

    def height(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Actual ground height at ``(x, y)`` (bilinear in a height field, 0 outside it)."""
        if self.kind == "plane" or self.heights is None:
            return self.nominal_height(x, y)
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        nx, ny = self.heights.shape
        fx = (x - self.origin[0]) / self.resolution
        fy = (y - self.origin[1]) / self.resolution
        inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
        fx = np.clip(fx, 0, nx - 1 - 1e-9)
        fy = np.clip(fy, 0, ny - 1 - 1e-9)
        ix, iy = np.floor(fx).astype(int), np.floor(fy).astype(int)
        tx, ty = fx - ix, fy - iy
        h = self.heights
        val = (
            h[ix, iy] * (1 - tx) * (1 - ty)
            + h[ix + 1, iy] * tx * (1 - ty)
            + h[ix, iy + 1] * (1 - tx) * ty
            + h[ix + 1, iy + 1] * tx * ty
        )
        return np.where(inside, val, 0.0)


def level(friction: float = 0.8) -> Terrain:
    """A level plane."""
    return Terrain(kind="plane", name="level", friction=friction)


def incline(degrees: float = 5.0, friction: float = 0.8) -> Terrain:
    """A plane inclined by ``degrees``, uphill in the walking direction (+x)."""
    return Terrain(kind="plane", name="incline", slope=math.radians(degrees), friction=friction)


def _grid(length: float, width: float, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    nx = int(round(length / resolution)) + 1
    ny = int(round(width / resolution)) + 1
    return np.arange(nx) * resolution, np.zeros((nx, ny))


def _quantize(h: np.ndarray, vertical: float) -> np.ndarray:
    return np.round(h / vertical) * vertical


def flat_field(length: float = 50.0, width: float = 8.0, resolution: float = 0.1, start: float = -5.0) -> Terrain:
    """A flat height field (the reference terrain of height-field experiments)."""
    _, h = _grid(length, width, resolution)
    return Terrain("heightfield", "flat_field", heights=h, resolution=resolution, origin=(start, -width / 2))


def gaps(
    seed: int = 0,
    length: float = 50.0,
    width: float = 8.0,
    resolution: float = 0.1,
    vertical: float = 0.005,
    gap_width: tuple[float, float] = (0.25, 1.0),
    spacing: tuple[float, float] = (1.0, 3.0),
    depth: float = 3.0,
    ramp: int = 5,
    first: float = 2.0,
    start: float = -5.0,
) -> Terrain:
    """Gaps across the walking direction: widths in ``gap_width`` (ramping up over the first ``ramp``
    gaps), ``spacing`` apart, ``depth`` deep, the first ``first`` metres ahead of the start."""
    rng = np.random.default_rng(seed)
    xs, h = _grid(length, width, resolution)
    xs = xs + start
    x, k = first, 0
    while x < start + length:
        scale = min(1.0, (k + 1) / ramp)
        w = gap_width[0] + scale * (rng.uniform(*gap_width) - gap_width[0])
        h[(xs >= x) & (xs < x + w), :] = -depth
        x += w + rng.uniform(*spacing)
        k += 1
    return Terrain("heightfield", "gaps", heights=_quantize(h, vertical), resolution=resolution,
                   origin=(start, -width / 2), seed=seed)


def walls(
    seed: int = 0,
    length: float = 50.0,
    width: float = 8.0,
    resolution: float = 0.1,
    vertical: float = 0.005,
    height: tuple[float, float] = (0.5, 1.0),
    spacing: tuple[float, float] = (2.0, 3.0),
    thickness: float = 0.5,
    ramp: int = 10,
    first: float = 2.0,
    start: float = -5.0,
) -> Terrain:
    """Walls across the walking direction: heights in ``height`` (ramping up over the first ``ramp``
    walls), ``spacing`` apart, ``thickness`` thick."""
    rng = np.random.default_rng(seed)
    xs, h = _grid(length, width, resolution)
    xs = xs + start
    x, k = first, 0
    while x < start + length:
        scale = min(1.0, (k + 1) / ramp)
        wall = scale * rng.uniform(*height)
        h[(xs >= x) & (xs < x + thickness), :] = wall
        x += thickness + rng.uniform(*spacing)
        k += 1
    return Terrain("heightfield", "walls", heights=_quantize(h, vertical), resolution=resolution,
                   origin=(start, -width / 2), seed=seed)


def make_terrain(name: str, **params: object) -> Terrain:
    """Build a terrain by name: one of :data:`TERRAINS`.

    Raises:
        UnknownComponentError: for an unknown name.
        ConfigError: for parameters the terrain does not take.
    """
    makers = {"level": level, "incline": incline, "flat_field": flat_field, "gaps": gaps, "walls": walls}
    if isinstance(name, Terrain):
        return name
    if name not in makers:
        raise unknown_name("terrain", str(name), makers)
    try:
        return makers[name](**params)  # type: ignore[operator]
    except TypeError as exc:
        raise ConfigError(f"Bad parameters {params} for terrain '{name}': {exc}") from None
