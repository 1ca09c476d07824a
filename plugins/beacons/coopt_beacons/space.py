"""The design space ``beacon_grid``: one choice among "none" and C channels per candidate location."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from coopt_beacons.floorplan import FloorPlan, load_floorplan
from coopt_beacons.handcrafted import handcrafted_allocation
from coopt_core.design_space import Design, DesignSpace
from coopt_core.errors import ConfigError, InvalidDesignError

MAX_CHANNELS = 64


class BeaconGridSpace(DesignSpace):
    """Beacon allocations over the candidate grid of a floor plan.

    A design is an int64 array of length ``L = nx * ny`` with values in ``0..C``: 0 places no beacon
    at that location, ``c`` places a beacon on channel ``c``. Location ``l = i * ny + j`` is grid
    column ``i``, row ``j`` (see :meth:`FloorPlan.candidate_locations`).

    The space has ``(C + 1) ** L`` designs; it does not offer enumeration (``size()`` is None), the
    exact count is :attr:`num_designs`.

    Args:
        map: A built-in map name (``office``, ``warehouse``, ``atrium``) or the path of a map file.
        channels: Number of channels C (the paper uses 4, 8 and 16).
        grid: ``[nx, ny]`` overriding the candidate grid given in the map file.
    """

    kind: ClassVar[str] = "beacon_allocation"

    def __init__(self, map: str = "office", channels: int = 8, grid: Sequence[int] | None = None) -> None:
        is_int = isinstance(channels, (int, np.integer)) and not isinstance(channels, bool)
        if not is_int or not 1 <= channels <= MAX_CHANNELS:
            raise ConfigError(
                f"space.channels must be an integer between 1 and {MAX_CHANNELS} (the paper uses 4, 8, 16); "
                f"got {channels!r}."
            )
        plan = load_floorplan(map)
        if grid is not None:
            if len(grid) != 2:
                raise ConfigError(f"space.grid must be [nx, ny] (two positive integers); got {list(grid)!r}.")
            plan = plan.with_grid(grid[0], grid[1])
        self.map_spec = str(map)
        self.plan: FloorPlan = plan
        self.channels = int(channels)
        self.locations = plan.candidate_locations()

    @property
    def num_locations(self) -> int:
        """Number of candidate locations L."""
        return self.plan.num_locations

    @property
    def num_designs(self) -> int:
        """``(C + 1) ** L``."""
        return (self.channels + 1) ** self.num_locations

    @property
    def feature_dim(self) -> int:
        return self.num_locations * (self.channels + 1)

    def describe(self) -> str:
        digits = self.num_locations * math.log10(self.channels + 1)
        return (
            f"{self.kind} space: {self.plan.nx}x{self.plan.ny} candidate locations on map '{self.plan.name}', "
            f"{self.channels} channels (about 10^{digits:.0f} allocations)"
        )

    def handcrafted(self, style: str, count: int | None = None, layout: str = "zoned") -> np.ndarray:
        """A handcrafted allocation (``"dense"`` like the paper's A, ``"sparse"`` like B).

        Args:
            style: ``"dense"`` or ``"sparse"``.
            count: Number of beacons (default: the paper's 544 / 180 of 625, scaled to L).
            layout: ``"zoned"`` or ``"interleaved"`` channels (see :mod:`coopt_beacons.handcrafted`).
        """
        return self.validate(handcrafted_allocation(self.locations, self.channels, style, count, layout))

    def beacons(self, design: Design) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(K, 2)`` (map units) and channels ``(K,)`` of the placed beacons."""
        alloc = self.validate(design)
        idx = np.nonzero(alloc)[0]
        return self.locations[idx], alloc[idx]

    # -- DesignSpace ----------------------------------------------------------------------
    def _sample(self, n: int, rng: np.random.Generator) -> list[Design]:
        return list(rng.integers(0, self.channels + 1, size=(n, self.num_locations)))

    def _default(self) -> Design:
        return handcrafted_allocation(self.locations, self.channels, "sparse")

    def _validate(self, design: Design) -> Design:
        try:
            arr = np.asarray(design)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.dtype.kind not in "iuf" or arr.ndim != 1 or arr.size != self.num_locations:
            shape = getattr(arr, "shape", None)
            raise InvalidDesignError(
                f"A '{self.name or 'beacon_grid'}' design is an integer array of length {self.num_locations} "
                f"(one entry per candidate location, values 0..{self.channels}); got shape {shape}."
            )
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr) & (arr == np.round(arr))):
            raise InvalidDesignError("Beacon allocations must hold whole numbers (0 = none, c = channel c).")
        arr = arr.astype(np.int64)
        bad = np.nonzero((arr < 0) | (arr > self.channels))[0]
        if bad.size:
            raise InvalidDesignError(
                f"Beacon allocation entry {int(bad[0])} is {int(arr[bad[0]])}; allowed values are 0 (no beacon) "
                f"to {self.channels} (channel)."
            )
        return arr

    def _features(self, design: Design) -> np.ndarray:
        onehot = np.zeros((self.num_locations, self.channels + 1), dtype=np.float32)
        onehot[np.arange(self.num_locations), design] = 1.0
        return onehot.reshape(-1)

    def _to_json(self, design: Design) -> Any:
        return {
            "map": self.plan.name,
            "grid": [self.plan.nx, self.plan.ny],
            "channels": self.channels,
            "beacons": int(np.count_nonzero(design)),
            "allocation": [int(v) for v in design],
        }

    def _from_json(self, data: Any) -> Design:
        if isinstance(data, dict):
            if "allocation" not in data:
                raise InvalidDesignError("A beacon_grid design in JSON needs an 'allocation' list.")
            if "channels" in data and int(data["channels"]) != self.channels:
                raise InvalidDesignError(
                    f"The design uses {data['channels']} channels; this space has {self.channels}."
                )
            if "grid" in data and list(data["grid"]) != [self.plan.nx, self.plan.ny]:
                raise InvalidDesignError(
                    f"The design is for a {data['grid']} grid; this space's grid is {[self.plan.nx, self.plan.ny]}."
                )
            data = data["allocation"]
        return np.asarray(data)
