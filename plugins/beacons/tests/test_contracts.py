"""The core's algorithm contract on ``end_to_end``, ``fixed_allocation`` and ``knn`` (a one-room map)."""

from __future__ import annotations

from pathlib import Path

from coopt_core.testing import AlgorithmContract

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


def tiny(tmp_dir: Path, *extra: str, trained: bool = True) -> list[str]:
    """Overrides of a run on a 5 x 4 grid of the one-room map, with a small network where one is trained."""
    room = tmp_dir / "room.txt"
    room.write_text(ONE_ROOM)
    base = ["+space=beacon_grid", "budget=smoke", f"space.map={room}", "space.channels=2", "space.grid=[5,4]",
            "task.test_spacing=100"]
    if trained:
        base += ["controller.blocks=1", "controller.width=32", "algorithm.batch_size=64", "algorithm.chunk=20"]
    return base + list(extra)


class BeaconsContract(AlgorithmContract):
    timing_metrics = ("iterations_per_s",)


class TestEndToEnd(BeaconsContract):
    def overrides(self, tmp_dir: Path) -> list[str]:
        return tiny(tmp_dir, "algorithm.iterations=80")


class TestFixedAllocation(BeaconsContract):
    def overrides(self, tmp_dir: Path) -> list[str]:
        return tiny(tmp_dir, "+algorithm=fixed_allocation", "algorithm.allocation=sparse", "algorithm.iterations=80")


class TestKNN(BeaconsContract):
    interrupt_after = None  # one iteration: the database is built and evaluated at once

    def overrides(self, tmp_dir: Path) -> list[str]:
        return tiny(tmp_dir, "+algorithm=knn", "algorithm.allocation=dense", "algorithm.database=400", trained=False)
