"""Handcrafted allocations, the baselines of table 2.1: dense (like A) and sparse (like B).

Beacons are spread evenly by farthest-point sampling over the candidate grid. Channels follow one
of two layouts:

- ``zoned`` (default): the map is cut into C rectangular zones as close to square as possible
  (4 x 2 for 8 channels on a 1 x 0.7 map) and every beacon in a zone uses that zone's channel. The
  strongest channel then tells the zone and the powers the position inside it. This is the better
  of the two by far (kNN RMSE about 0.08 on Map 1, in line with the paper's handcrafted results).
- ``interleaved``: the frequency-reuse layout of communication networks, each beacon taking the
  channel whose nearest same-channel beacon is farthest away. It minimizes interference but repeats
  the same local pattern everywhere, so locations far apart measure alike (kNN RMSE near chance).
"""

from __future__ import annotations

import numpy as np

from coopt_core.errors import ConfigError

DENSE_FRACTION = 544 / 625
"""Handcrafted A of the paper places 544 of 625 beacons."""
SPARSE_FRACTION = 180 / 625
"""Handcrafted B places 180 of 625."""


def farthest_points(points: np.ndarray, count: int) -> np.ndarray:
    """Indices of ``count`` points chosen by farthest-point sampling, starting nearest the centre."""
    start = int(np.argmin(((points - points.mean(0)) ** 2).sum(1)))
    chosen = [start]
    dist = ((points - points[start]) ** 2).sum(1)
    for _ in range(count - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, ((points - points[nxt]) ** 2).sum(1))
    return np.asarray(chosen, dtype=np.int64)


def assign_channels(points: np.ndarray, order: np.ndarray, channels: int) -> np.ndarray:
    """Channels 1..C for the beacons at ``points[order]``, maximizing same-channel separation."""
    nearest = np.full(channels, np.inf)  # placeholder per channel, replaced per beacon below
    assigned: list[list[int]] = [[] for _ in range(channels)]
    out = np.zeros(len(order), dtype=np.int64)
    for k, idx in enumerate(order):
        for c in range(channels):
            members = assigned[c]
            nearest[c] = np.inf if not members else float(((points[members] - points[idx]) ** 2).sum(1).min())
        c = int(np.argmax(nearest))
        assigned[c].append(int(idx))
        out[k] = c + 1
    return out


LAYOUTS = ("zoned", "interleaved")


def zone_shape(channels: int, width: float, height: float) -> tuple[int, int]:
    """``(columns, rows)`` with ``columns * rows = channels`` and zones closest to square."""
    pairs = [(a, channels // a) for a in range(1, channels + 1) if channels % a == 0]
    return min(pairs, key=lambda p: abs(np.log((width / p[0]) / (height / p[1]))))


def zoned_channels(points: np.ndarray, order: np.ndarray, channels: int) -> np.ndarray:
    """Channels 1..C by rectangular zone of each beacon at ``points[order]``."""
    lo, hi = points.min(0), points.max(0)
    span = np.maximum(hi - lo, 1e-12)
    cols, rows = zone_shape(channels, float(span[0]), float(span[1]))
    rel = (points[order] - lo) / span
    zx = np.minimum((rel[:, 0] * cols).astype(np.int64), cols - 1)
    zy = np.minimum((rel[:, 1] * rows).astype(np.int64), rows - 1)
    return zx * rows + zy + 1


def handcrafted_allocation(
    points: np.ndarray, channels: int, style: str, count: int | None = None, layout: str = "zoned"
) -> np.ndarray:
    """A handcrafted allocation over candidate locations ``points``.

    Args:
        points: ``(L, 2)`` candidate locations.
        channels: Number of channels C.
        style: ``"dense"`` (like the paper's A: 544 of 625 locations) or ``"sparse"`` (like B: 180).
        count: Number of beacons; by default the paper's fraction of ``L``.
        layout: Channel layout, ``"zoned"`` or ``"interleaved"`` (see the module docstring).

    Returns:
        ``(L,)`` int64 allocation, 0 = no beacon, c = channel c.
    """
    fractions = {"dense": DENSE_FRACTION, "sparse": SPARSE_FRACTION}
    if style not in fractions:
        raise ConfigError(f"Unknown handcrafted allocation '{style}'; valid options: 'dense', 'sparse'.")
    n_loc = len(points)
    n = int(round(fractions[style] * n_loc)) if count is None else int(count)
    if not 1 <= n <= n_loc:
        raise ConfigError(f"A handcrafted allocation needs between 1 and {n_loc} beacons; got {n}.")
    if layout not in LAYOUTS:
        raise ConfigError(f"Unknown channel layout '{layout}'; valid options: 'zoned', 'interleaved'.")
    order = farthest_points(points, n)
    alloc = np.zeros(n_loc, dtype=np.int64)
    if layout == "zoned":
        alloc[order] = zoned_channels(points, order, channels)
    else:
        alloc[order] = assign_channels(points, order, channels)
    return alloc
