"""Passive stability of random grammar designs in each rigid simulator (zero actions).

Run: python bench/grammar/sim_stability.py [n_designs]

For each simulator, steps ``n`` random hexapod-grammar designs (uniform over the 5,992,704) with zero
actions for 250 control steps and reports the largest |observation| entry per design; the locomotion
observation is clipped to [-5, 5], so 5.0 means joint speeds exploded.
"""

from __future__ import annotations

import sys

import numpy as np


def main(n: int = 16) -> None:
    from coopt_grammar.space import HexapodGrammarSpace

    from coopt_core.registry import Registry

    reg = Registry()
    space = HexapodGrammarSpace()
    space.name = "hexapod_grammar"
    designs = space.sample(n, np.random.default_rng(0))
    for noise in (0.0, 0.1):
        task = reg.components["task"]["locomotion"].factory(reset_noise=noise)
        task.name = "locomotion"
        for sim_name in ("mujoco", "pybullet"):
            if sim_name not in reg.components["sim"]:
                continue
            sim = reg.components["sim"][sim_name].factory(executor="inline")
            sim.name = sim_name
            env = sim.make_batch(space, designs, task, seed=0)
            env.reset(seed=0)
            peak = np.zeros(n)
            for _ in range(250):
                peak = np.maximum(peak, np.abs(env.step(np.zeros((n, env.act_dim))).obs).max(1))
            env.close()
            print(f"{sim_name:9s} reset_noise={noise}: {int((peak >= 4.99).sum())}/{n} designs exploded; "
                  f"max |obs| {np.round(peak, 2).tolist()}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 16)
