from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from coopt_beacons.floorplan import builtin_maps, load_floorplan, parse_floorplan

from coopt_core.errors import ConfigError


def test_builtin_maps_load_and_one_is_irregular() -> None:
    names = builtin_maps()
    assert len(names) >= 3 and "map1" not in names
    irregular = 0
    for name in names:
        plan = load_floorplan(name)
        assert plan.num_locations == 625 and len(plan.walls) >= 10
        w = plan.walls
        slanted = (w[:, 0] != w[:, 2]) & (w[:, 1] != w[:, 3])
        irregular += bool(slanted.any())
    assert irregular >= 1


def test_map1_matches_the_paper(map1_path: Path) -> None:
    plan = load_floorplan(str(map1_path))
    assert (plan.width, plan.height, plan.nx, plan.ny) == (1000, 700, 25, 25)
    assert plan.extent == (1.0, 0.7)
    loc = plan.candidate_locations()
    assert loc.shape == (625, 2)
    assert loc[:, 0].min() > 0 and loc[:, 0].max() < 1.0 and loc[:, 1].max() < 0.7
    np.testing.assert_allclose(np.unique(loc[:, 0]), np.linspace(0, 1, 27)[1:-1])
    points, shape = plan.test_grid(4.0)
    assert shape == (250, 175) and points[0].tolist() == [0.001, 0.001]
    # the four outer walls are dropped from crossing counts, the rest kept
    assert len(plan.interior_walls()) == len(plan.walls) - 4


def test_comments_blank_lines_and_grid_override(room_map: Path) -> None:
    plan = load_floorplan(str(room_map))
    assert (plan.nx, plan.ny, len(plan.walls)) == (4, 3, 8)
    assert plan.with_grid(5, 6).num_locations == 30
    with pytest.raises(ConfigError, match="positive integer"):
        plan.with_grid(0, 3)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", r"empty"),
        ("1000\n25 25\n", r":1: expected the map size 'width height' \(2 numbers\), found 1"),
        ("1000 abc\n25 25\n", r":1: expected the map size .*'abc' is not a number"),
        ("1000 700\n", r"ends after line 1; expected the candidate grid"),
        ("1000 700\n25.5 25\n", r":2: the candidate grid 'nx ny' must be two positive integers"),
        ("# header\n1000 700\n25 25\n0 0 10\n", r":4: expected a wall segment 'x1 y1 x2 y2' \(4 numbers\), found 3"),
        ("1000 700\n25 25\n0 0 10 10\n\n0 0 2000 0\n", r":5: wall coordinate x2=2000 lies outside the map"),
        ("1000 700\n25 25\n5 5 5 5\n", r":3: wall segment has zero length"),
        ("1000 700\n25 25\n0 0 nan 1\n", r":3: .*'nan' is not a finite number"),
        ("-5 700\n25 25\n", r":1: width and height must be positive"),
    ],
)
def test_malformed_maps_name_the_line(text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse_floorplan(text, name="bad.txt")


def test_malformed_file_loads_nothing(tmp_path: Path) -> None:
    path = tmp_path / "broken.txt"
    path.write_text("1000 700\n25 25\n0 0 100 0\n0 0 100 x\n")
    with pytest.raises(ConfigError, match=r"broken.txt:4: expected a wall segment"):
        load_floorplan(str(path))


def test_unknown_map_name_suggests_builtin() -> None:
    with pytest.raises(ConfigError, match=r"Unknown floor plan 'ofice'.*Did you mean 'office'\?.*Built-in maps"):
        load_floorplan("ofice")
