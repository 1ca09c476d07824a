"""Rollout speed of 16 different grammar designs vs the physics limit, and the transformer's forward pass.

Run: python bench/grammar/bench_speed.py

- physics limit: ``mj_step`` of the same 16 MuJoCo models in one Python loop (one thread), no
  observation or reward work;
- rollout: the ``mujoco`` simulator's batch (inline executor, one process) stepping the 16 designs
  with random actions, counted in physics steps (control steps x frame_skip);
- policy: the ``morphology_transformer`` forward (actions + values) on 64 different designs.
"""

from __future__ import annotations

import time

import numpy as np
import torch


def main() -> None:
    import mujoco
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

    models = [mujoco.MjModel.from_xml_string(space.mjcf(d)) for d in designs]
    for m in models:
        m.opt.timestep = task.params["timestep"]
    datas = [mujoco.MjData(m) for m in models]
    for m, d in zip(models, datas):  # settle first, as a rollout would be mid-episode
        for _ in range(200):
            mujoco.mj_step(m, d)
    n = 400
    t = time.perf_counter()
    for _ in range(n):
        for m, d in zip(models, datas):
            d.ctrl[:] = np.random.uniform(-1, 1, m.nu)
            mujoco.mj_step(m, d)
    limit = 16 * n / (time.perf_counter() - t)
    print(f"physics limit (mj_step, 16 models, 1 thread): {limit:,.0f} steps/s")

    sim = reg.components["sim"]["mujoco"].factory(executor="inline")
    sim.name = "mujoco"
    env = sim.make_batch(space, designs, task, seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        env.step(rng.uniform(-1, 1, (16, env.act_dim)))
    steps = 200
    t = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, (16, env.act_dim)))
    rate = 16 * steps * task.params["frame_skip"] / (time.perf_counter() - t)
    env.close()
    print(f"mujoco batch of 16 designs (inline): {rate:,.0f} physics steps/s = {rate / limit:.0%} of the limit")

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
