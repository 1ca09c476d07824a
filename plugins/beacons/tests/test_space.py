from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from coopt_beacons.space import BeaconGridSpace

from coopt_core.errors import ConfigError, InvalidDesignError
from coopt_core.testing import DesignSpaceContract


class TestBeaconGridContract(DesignSpaceContract):
    def make_space(self) -> BeaconGridSpace:
        space = BeaconGridSpace("office", channels=4, grid=[6, 5])
        space.name = "beacon_grid"
        return space

    def invalid_designs(self) -> list:
        return [None, "not a design", np.zeros(29, dtype=int), np.full(30, 5), np.full(30, -1), np.full(30, 0.5)]


def test_handcrafted_like_the_paper() -> None:
    space = BeaconGridSpace("office", channels=8)
    dense, sparse = space.handcrafted("dense"), space.handcrafted("sparse")
    assert np.count_nonzero(dense) == 544 and np.count_nonzero(sparse) == 180
    for alloc in (dense, sparse, space.handcrafted("sparse", layout="interleaved")):
        used = np.unique(alloc[alloc > 0])
        assert used.tolist() == list(range(1, 9))  # every channel is used
    # sparse beacons are spread out: no two are neighbours on the grid
    xy, ch = space.beacons(sparse)
    d = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) + np.eye(len(xy))
    assert d.min() > 0.035
    # zoned: 4 x 2 zones over the candidate grid's extent, one channel each
    lo, span = space.locations.min(0), np.ptp(space.locations, axis=0)
    zone = (np.minimum((xy[:, 0] - lo[0]) / span[0] * 4, 3).astype(int) * 2 + ((xy[:, 1] - lo[1]) / span[1] >= 0.5))
    for z in range(8):
        assert len(set(ch[zone == z].tolist())) == 1
    # interleaved: same-channel beacons are kept apart (random channels would put some pair at the minimum)
    xy, ch = space.beacons(space.handcrafted("sparse", layout="interleaved"))
    d = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) + np.eye(len(xy))
    assert d[ch[:, None] == ch[None]].min() > 1.5 * d.min()


def test_json_keeps_map_and_rejects_other_grids() -> None:
    space = BeaconGridSpace("office", channels=8)
    data = space.to_json(space.default())
    assert data["map"] == "office" and data["beacons"] == 180 and len(data["allocation"]) == 625
    other = BeaconGridSpace("office", channels=8, grid=[5, 5])
    with pytest.raises(InvalidDesignError, match="grid"):
        other.from_json(data)
    with pytest.raises(InvalidDesignError, match="channels"):
        BeaconGridSpace("office", channels=4).from_json(data)


def test_bad_parameters(map1_path: Path) -> None:
    with pytest.raises(ConfigError, match="channels"):
        BeaconGridSpace("office", channels=0)
    with pytest.raises(ConfigError, match="grid"):
        BeaconGridSpace("office", grid=[5])
    assert BeaconGridSpace(str(map1_path)).plan.name == "map1"
    assert "10^596" in BeaconGridSpace("office").describe()
