"""Speed of the grammar engine and of compiling designs (run: python bench/grammar/bench_grammar.py).

Measures: exact counting of the hexapod grammar, uniform sampling, JSON round trip, compiling a
design to a RobotDescription and MJCF, building the MuJoCo model, and passive settling of random
designs on flat ground (3 s of physics each).
"""

from __future__ import annotations

import json
import time

import numpy as np


def main() -> None:
    import mujoco
    from coopt_grammar import Counter, load_grammar
    from coopt_grammar.space import HexapodGrammarSpace

    g = load_grammar("hexapod")
    t = time.perf_counter()
    reps = 20
    for _ in range(reps):
        c = Counter(g)
    print(f"count hexapod grammar: {c.total:,} designs in {(time.perf_counter() - t) / reps * 1e3:.2f} ms")

    space = HexapodGrammarSpace()
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    designs = space.sample(2000, rng)
    print(f"uniform sampling: {2000 / (time.perf_counter() - t):,.0f} designs/s")
    t = time.perf_counter()
    for d in designs[:500]:
        space.from_json(json.loads(json.dumps(space.to_json(d))))
    print(f"JSON round trip: {(time.perf_counter() - t) / 500 * 1e6:.0f} us/design")

    t = time.perf_counter()
    xmls = [space.mjcf(d) for d in designs[:200]]
    print(f"compile to RobotDescription + MJCF: {(time.perf_counter() - t) / 200 * 1e3:.2f} ms/design")
    t = time.perf_counter()
    models = [mujoco.MjModel.from_xml_string(x) for x in xmls]
    print(f"MJCF -> MjModel: {(time.perf_counter() - t) / 200 * 1e3:.2f} ms/design")

    settled, steps, t = 0, 0, time.perf_counter()
    for m in models:
        data = mujoco.MjData(m)
        n = int(3.0 / m.opt.timestep)
        for _ in range(n):
            mujoco.mj_step(m, data)
        steps += n
        settled += bool(np.all(np.isfinite(data.qvel)) and np.abs(data.qvel).max() < 2.0)
    dt = time.perf_counter() - t
    print(f"passive settling: {settled}/{len(models)} random designs at rest after 3 s; "
          f"{steps / dt:,.0f} mj_step/s (one thread)")
    dofs = [m.nu for m in models]
    print(f"actuated DoFs of sampled designs: min {min(dofs)}, mean {np.mean(dofs):.1f}, max {max(dofs)}")


if __name__ == "__main__":
    main()
