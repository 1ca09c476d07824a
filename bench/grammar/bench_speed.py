"""Rollout speed of 16 different grammar designs vs the physics limit, and the transformer's forward pass.

Run: OMP_NUM_THREADS=1 python bench/grammar/bench_speed.py [--repeats 3] [--workers 2]

The physics limit (defined as in ``bench/rigid/bench_mujoco_batch.py``) is ``mujoco.rollout`` stepping the very models
the simulator builds (the task's terrain, the Flat height field by default, and the same sensors),
open-loop for 400 physics steps per call, with nothing else in the loop. The designs differ in size,
so ``rollout`` takes one model per call: one thread makes the 16 calls in turn, and for all cores a
pool of threads makes them concurrently (``rollout`` releases the GIL).

- ``inline``: the ``mujoco`` simulator's batch with the ``inline`` executor (one thread) against the
  one-thread limit;
- ``rollout`` (the default executor) and ``threads`` on ``--workers`` threads against the pooled limit.

Rates are physics steps (control steps x frame skip) per second of wall time and per CPU-second of
this process (threads included). On a shared machine the configurations run round-robin and the best
sample of each is kept. Also: the ``morphology_transformer`` forward (actions + values) on 64 designs.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch


def physics_limit(compiled: list, steps: int, threads: int, seed: int = 0) -> tuple[float, float]:
    """Open-loop ``mujoco.rollout`` of every model, ``steps`` physics steps each."""
    import mujoco
    from mujoco import rollout

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    rng = np.random.default_rng(seed)
    jobs = []
    for c in compiled:
        m, d = c.model, c.data
        state = np.zeros((1, mujoco.mj_stateSize(m, spec)))
        mujoco.mj_getState(m, d, state[0], spec)
        ctrl = rng.uniform(-1, 1, size=(1, steps, m.nu))
        out = (np.zeros((1, steps, state.shape[1])), np.zeros((1, steps, m.nsensordata)))
        jobs.append((m, mujoco.MjData(m), state, ctrl, out, rollout.Rollout(nthread=0)))  # runs on the caller

    def one(job) -> None:
        m, d, state, ctrl, (out_state, out_sens), runner = job
        runner.rollout([m], [d], state, ctrl, state=out_state, sensordata=out_sens, skip_checks=True, nstep=steps,
                       control_spec=int(mujoco.mjtState.mjSTATE_CTRL))

    jobs.sort(key=lambda j: -j[0].nv)  # longest first, so that the threads finish together
    pool = ThreadPoolExecutor(threads) if threads > 1 else None
    t, c = time.perf_counter(), time.process_time()
    if pool is None:
        for j in jobs:
            one(j)
    else:
        list(pool.map(one, jobs))
    dt, dc = time.perf_counter() - t, time.process_time() - c
    if pool is not None:
        pool.shutdown()
    work = len(jobs) * steps
    return work / dt, work / dc


def ours(reg, space, designs, task, executor: str, workers: int, steps: int) -> tuple[float, float, list]:
    """The ``mujoco`` simulator's batch with random actions; also returns its compiled models."""
    sim = reg.components["sim"]["mujoco"].factory(executor=executor, workers=workers)
    sim.name = "mujoco"
    env = sim.make_batch(space, designs, task, seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps + 20, len(designs), env.act_dim))
    for a in actions[:20]:  # settle, as a rollout would be mid-episode
        env.step(a)
    t, c = time.perf_counter(), time.process_time()
    for a in actions[20:]:
        env.step(a)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    compiled = list(env.executor.workers[0].runner.shard.compiled)
    env.close()
    work = len(designs) * steps * task.params["frame_skip"]
    return work / dt, work / dc, compiled


def baseline(path: str, executor: str, workers: int, steps: int) -> tuple[float, float]:
    """:func:`ours` with another version of the plugins first on ``PYTHONPATH``, in a subprocess.

    E.g. ``OLD/plugins/mujoco:OLD/plugins/robot`` for a second checkout ``OLD``: before/after
    figures from one round-robin run.
    """
    import json
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parent)
    code = (f"import json, sys; sys.path.insert(0, {here!r}); import numpy as np; from bench_speed import ours; "
            "from coopt_grammar.space import HexapodGrammarSpace; from coopt_core.registry import Registry; "
            "space = HexapodGrammarSpace(); space.name = 'hexapod_grammar'; "
            "designs = space.sample(16, np.random.default_rng(0)); reg = Registry(); "
            "task = reg.components['task']['nlimb_locomotion'].factory(); task.name = 'nlimb_locomotion'; "
            f"print(json.dumps(ours(reg, space, designs, task, {executor!r}, {workers}, {steps})[:2]))")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([path, os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    wall, cpu = json.loads(out.stdout.strip().splitlines()[-1])
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--steps", type=int, default=100, help="control steps per sample")
    ap.add_argument("--skip-policy", action="store_true")
    ap.add_argument("--baseline", help="PYTHONPATH of another version of the plugins: time its inline and "
                                       "rollout batches too, round-robin with the rest (see baseline())")
    args = ap.parse_args()
    from coopt_grammar.space import HexapodGrammarSpace
    from coopt_grammar.transformer_policy import MorphologyTransformerPolicy

    from coopt_core.registry import Registry

    torch.set_num_threads(1)
    space = HexapodGrammarSpace()
    space.name = "hexapod_grammar"
    designs = space.sample(16, np.random.default_rng(0))
    reg = Registry()
    task = reg.components["task"]["nlimb_locomotion"].factory()
    task.name = "nlimb_locomotion"
    print(f"load average before: {os.getloadavg()[0]:.2f}; task terrain {task.params['terrain']}", flush=True)

    fs = task.params["frame_skip"]
    _, _, compiled = ours(reg, space, designs, task, "inline", 1, 5)  # the models the batch steps, settled
    w = args.workers
    runs = {
        "limit_1_thread": lambda: physics_limit(compiled, args.steps * fs, 1),
        "inline": lambda: ours(reg, space, designs, task, "inline", 1, args.steps)[:2],
        f"limit_{w}_threads": lambda: physics_limit(compiled, args.steps * fs, w),
        f"rollout_{w}": lambda: ours(reg, space, designs, task, "rollout", w, args.steps)[:2],
        f"threads_{w}": lambda: ours(reg, space, designs, task, "threads", w, args.steps)[:2],
    }
    pairs = [("inline", "limit_1_thread"), (f"rollout_{w}", f"limit_{w}_threads"),
             (f"threads_{w}", f"limit_{w}_threads")]
    if args.baseline:
        runs["baseline_inline"] = lambda: baseline(args.baseline, "inline", 1, args.steps)
        runs[f"baseline_rollout_{w}"] = lambda: baseline(args.baseline, "rollout", w, args.steps)
        pairs += [("baseline_inline", "limit_1_thread"), (f"baseline_rollout_{w}", f"limit_{w}_threads")]
    samples: dict[str, list[tuple[float, float]]] = {k: [] for k in runs}
    for _ in range(args.repeats):
        for k, fn in runs.items():
            samples[k].append(fn())
    best = {k: (max(w for w, _ in v), max(c for _, c in v)) for k, v in samples.items()}
    for k, v in samples.items():
        print(f"{k:18s} best {best[k][0]:9,.0f} physics steps/s wall, {best[k][1]:9,.0f} per CPU-second; "
              f"wall samples {[round(w) for w, _ in v]}")
    for ours_key, limit_key in pairs:
        o, lim = best[ours_key], best[limit_key]
        print(f"{ours_key} vs {limit_key}: {o[0] / lim[0]:.0%} wall, {o[1] / lim[1]:.0%} per CPU-second")
    print(f"load average after: {os.getloadavg()[0]:.2f}")

    if args.skip_policy:
        return
    many = space.sample(64, np.random.default_rng(1))
    obs_dim, act_dim = space.padded_sizes()
    feats = torch.tensor(np.stack([space.features(d) for d in many]))
    for d_model, embed, hidden in ((64, 32, 64), (256, 64, 256)):
        torch.manual_seed(0)
        pol = MorphologyTransformerPolicy("hexapod", obs_dim=obs_dim, act_dim=act_dim, feat_dim=space.feature_dim,
                                          d_model=d_model, embed=embed, hidden=hidden)
        x = pol.inputs(torch.randn(64, obs_dim), feats)
        with torch.no_grad():
            pol(x)  # builds and caches the 64 token layouts
            reps = 20
            t = time.perf_counter()
            for _ in range(reps):
                pol(x)
        ms = (time.perf_counter() - t) / reps * 1e3
        print(f"transformer forward, 64 mixed morphologies, d_model {d_model}: {ms:.1f} ms "
              f"({ms / 64 * 1e3:.0f} us/sample)")


if __name__ == "__main__":
    main()
