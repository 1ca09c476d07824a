from __future__ import annotations

import numpy as np
import torch
from coopt_beacons.floorplan import load_floorplan
from coopt_beacons.geometry import count_crossings, count_crossings_reference


def _counts(beacons: list, receivers: list, walls: list) -> np.ndarray:
    return count_crossings(torch.tensor(beacons, dtype=torch.float32), torch.tensor(receivers, dtype=torch.float32),
                           torch.tensor(walls, dtype=torch.float32)).numpy().astype(int)


def test_hand_drawn_single_wall() -> None:
    wall = [[0.5, 0.0, 0.5, 1.0]]
    got = _counts([[0.25, 0.5]], [[0.75, 0.5], [0.4, 0.9], [0.75, 0.0001], [0.75, 0.99]], wall)
    assert got.tolist() == [[1, 0, 1, 1]]
    # a line passing beyond the end of a short wall does not cross it
    assert _counts([[0.25, 0.5]], [[0.75, 0.9]], [[0.5, 0.0, 0.5, 0.6]]).tolist() == [[0]]
    # a beacon on the wall's line (beyond its end) never crosses it
    assert _counts([[0.5, 0.8]], [[0.2, 0.1], [0.9, 0.1]], [[0.5, 0.0, 0.5, 0.6]]).tolist() == [[0, 0]]


def test_hand_drawn_room_and_diagonals() -> None:
    box = [[0.4, 0.25, 0.6, 0.25], [0.6, 0.25, 0.6, 0.45], [0.6, 0.45, 0.4, 0.45], [0.4, 0.45, 0.4, 0.25]]
    beacons = [[0.5, 0.35], [0.1, 0.35]]  # inside the room, outside it
    receivers = [[0.52, 0.3], [0.9, 0.35], [0.1, 0.6], [0.9, 0.36], [0.5, 0.6]]
    assert _counts(beacons, receivers, box).tolist() == [[0, 1, 1, 1, 1], [1, 2, 0, 2, 0]]
    # two crossing diagonal walls (an X) and one beacon-receiver line through both halves
    x_walls = [[0.0, 0.0, 1.0, 1.0], [0.0, 1.0, 1.0, 0.0]]
    assert _counts([[0.5, 0.1]], [[0.45, 0.9], [0.9, 0.5], [0.6, 0.2]], x_walls).tolist() == [[2, 1, 0]]


def test_matches_textbook_orientation_test_on_real_maps() -> None:
    gen = torch.Generator().manual_seed(0)
    for name in ("office", "atrium", "warehouse"):
        plan = load_floorplan(name)
        walls = torch.as_tensor(plan.walls_map, dtype=torch.float32)
        beacons = torch.as_tensor(plan.candidate_locations(), dtype=torch.float32)[::7]
        receivers = torch.rand(300, 2, generator=gen) * torch.tensor(plan.extent)
        fast = count_crossings(beacons, receivers, walls).long()
        slow = count_crossings_reference(beacons, receivers, walls)
        assert torch.equal(fast, slow), name
        assert fast.float().mean() > 0.5  # the maps do block lines of sight
        # the border walls never matter for interior points
        inner = count_crossings(beacons, receivers, torch.as_tensor(plan.interior_walls(), dtype=torch.float32))
        assert torch.equal(inner.long(), fast)
