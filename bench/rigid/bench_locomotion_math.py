"""Cost of the locomotion task's per-step math alone (rewards, terminations, observations).

The runner steps an engine that does nothing, so only :class:`coopt_robot.locomotion.LocomotionRunner`
is timed: microseconds of CPU per control step for a whole batch (best of 5).

Usage:
    OMP_NUM_THREADS=1 python bench/rigid/bench_locomotion_math.py
    # another version, for comparison (a second checkout OLD): PYTHONPATH=OLD/plugins/robot python bench/rigid/bench_locomotion_math.py
"""

from __future__ import annotations

import time

import numpy as np
from coopt_robot.locomotion import LocomotionRunner, LocomotionTask, RigidShard


class NullShard(RigidShard):
    """An engine whose robots hover at 0.7 m and never move."""

    def build(self, robots, terrain, task) -> None:
        self.robots = robots

    def set_state(self, i, root_pos, q) -> None:
        pass

    def step(self, actions) -> None:
        pass

    def read(self, out) -> None:
        out.torso_pos[:, 2] = 0.7


def us_per_step(robots: list, task: LocomotionTask, n: int = 2000) -> float:
    r = LocomotionRunner(NullShard(), robots, task, seed=0)
    r.reset()
    a = np.random.default_rng(0).uniform(-1, 1, (len(robots), r.jmask.shape[1]))
    best = float("inf")
    for _ in range(5):
        t = time.process_time()
        for _ in range(n // 5):
            r.step(a)
        best = min(best, (time.process_time() - t) / (n // 5))
    return best * 1e6


def main() -> None:
    from coopt_grammar.space import HexapodGrammarSpace
    from coopt_roboschool.spaces import AntSpace

    ant, g = AntSpace(), HexapodGrammarSpace()
    ants = [ant.to_robot(d) for d in ant.sample(64, np.random.default_rng(0))]
    hexapods = [g.robot(d) for d in g.sample(16, np.random.default_rng(0))]
    print(f"64 Ant designs, level: {us_per_step(ants, LocomotionTask()):.0f} us per control step")
    print(f"16 hexapod designs, flat_field: {us_per_step(hexapods, LocomotionTask(terrain='flat_field')):.0f} us")
    print(f"16 hexapod designs, gaps + height scan: "
          f"{us_per_step(hexapods, LocomotionTask(terrain='gaps', height_scan=True)):.0f} us")


if __name__ == "__main__":
    main()
