"""Shared fixtures of the beacons plugin tests."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
MAP1 = REPO.parent / "shared" / "maps" / "map1.txt"

ONE_ROOM = """\
# a 1000 x 700 map with a closed room in the middle (a box of four walls)
1000 700
4 3
0 0 1000 0
1000 0 1000 700
1000 700 0 700
0 700 0 0
400 250 600 250
600 250 600 450
600 450 400 450
400 450 400 250
"""


@pytest.fixture
def map1_path() -> Path:
    if not MAP1.is_file():
        pytest.skip(f"the paper's Map 1 is not at {MAP1}")
    return MAP1


@pytest.fixture
def room_map(tmp_path: Path) -> Path:
    path = tmp_path / "room.txt"
    path.write_text(ONE_ROOM)
    return path
