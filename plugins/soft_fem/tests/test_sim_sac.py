"""Simulator/env conformance (tiny cached reduction), SAC learning on a toy, expert baseline, plugin."""

import numpy as np
import pytest
import torch
from coopt_soft_fem.env import PressureMap
from coopt_soft_fem.expert import ExpertGait, sine_gait_distance
from coopt_soft_fem.sac import SACTrainer
from coopt_soft_fem.simulator import SoftFemSimulator
from coopt_soft_fem.space import BASELINE, SoftCrawlerSpace
from coopt_soft_fem.task import CrawlTask
from omegaconf import OmegaConf
from soft_toys import BanditSim

from coopt_core.errors import ConfigError, IncompatibleComponentsError
from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.testing import EpisodicSimulatorContract, PluginContract

TINY_LEG = {"n_chambers": 1, "chamber_length": 10.0}  # same as conftest.TINY_LEG


def _space():
    s = SoftCrawlerSpace()
    s.name = "soft_crawler"
    return s


def _task(seconds=2.0):
    t = CrawlTask(episode_seconds=seconds)
    t.name = "crawl"
    return t


def _sim(**kw):
    s = SoftFemSimulator(leg=TINY_LEG, **kw)
    s.name = "soft_fem"
    return s


class TestSoftFemContract(EpisodicSimulatorContract):
    steps = 4  # each action is a control period of simulation

    @pytest.fixture(autouse=True)
    def _cache(self, tiny_cache):
        yield

    def make_simulator(self):
        return _sim(control_period=0.1)

    def make_space(self):
        return _space()

    def make_task(self):
        return _task(0.4)


def test_env_semantics(tiny_cache):
    env = _sim().make_env(_space(), BASELINE, _task(3.0))
    assert env.observation_space.shape == (12,) and env.action_space.shape == (3,)
    assert float(env.action_space.high[0]) == 90.0
    obs, _ = env.reset()
    assert np.all(obs == -1.0)
    total, steps = 0.0, 0
    for a in ([90, 0, 0], [0, 90, 0], [90, 90, 0]):
        obs, r, term, trunc, info = env.step(np.array(a, dtype=np.float32))
        total += r
        steps += 1
        # regulators slew at 150 kPa/s: one second cannot reach 90 from 0 and back
        assert np.all(info["pressure"] <= 90.0) and not term
    assert trunc and steps == 3
    np.testing.assert_allclose(obs.reshape(4, 3)[1:], np.array([[90, 0, 0], [0, 90, 0], [90, 90, 0]]) / 45 - 1)
    assert np.isfinite(total)


@pytest.mark.parametrize("limit, reason", [({"max_speed": 1.0}, "exceeds max_speed"),
                                           ({"max_accel": 100.0}, "velocity jumped")])
def test_unstable_episode_is_flagged(tiny_cache, limit, reason):
    sim = _sim().with_params(**limit)
    env = sim.make_env(_space(), BASELINE, _task())
    env.reset()
    obs, r, term, trunc, info = env.step(np.array([90.0, 90.0, 90.0]))
    assert term and info["unstable"] and r == 0.0 and np.all(np.isfinite(obs))
    assert reason in info["reason"]


def test_full_and_reduced_behind_same_interface(tiny_cache):
    for mode in ("full", "reduced"):
        env = _sim(mode=mode).make_env(_space(), BASELINE, _task(1.0))
        env.reset()
        _, r, _, trunc, _ = env.step(np.array([90.0, 0.0, 0.0]))
        assert trunc and np.isfinite(r)


def test_batch_in_two_processes_equals_the_serial_batch(tiny_cache):
    designs = [BASELINE, (1, 2, 0, 3, 0, 1, 0, 0), (0, 1, 1, 0, 2, 0, 3, 0)]
    batches = [_sim(control_period=0.2, workers=w).make_batch(_space(), designs, _task(0.6), seed=0) for w in (1, 2)]
    assert type(batches[1]).__name__ == "ShardedDesignBatchEnv"
    try:
        assert np.array_equal(batches[0].reset(), batches[1].reset())
        for a in np.random.default_rng(0).uniform(-1, 1, (4, 3, 3)):  # crosses an episode end
            x, y = (b.step(a) for b in batches)
            assert np.array_equal(x.obs, y.obs) and np.array_equal(x.reward, y.reward)
            assert x.episodes == y.episodes
    finally:
        batches[1].close()


def test_bad_parameters_raise():
    with pytest.raises(ConfigError, match="sim.workers must be >= 1"):
        SoftFemSimulator(workers=0)
    with pytest.raises(ConfigError, match="Did you mean 'reduced'"):
        SoftFemSimulator(mode="reduce")
    with pytest.raises(ConfigError, match="row_precision 'singel'.*Did you mean 'single'"):
        SoftFemSimulator(row_precision="singel")
    with pytest.raises(ConfigError, match="sim.preset 'acurate' is not a reduction preset. Did you mean 'accurate'"):
        SoftFemSimulator(preset="acurate")
    with pytest.raises(ConfigError, match="friction_solver 'newtn' .*Did you mean 'newton'.*'schedule', 'newton'"):
        SoftFemSimulator(friction_solver="newtn")
    with pytest.raises(ConfigError, match="unknown field"):
        SoftFemSimulator(leg={"chambers": 3})
    with pytest.raises(ConfigError, match="'refine' must be an integer >= 1"):
        SoftFemSimulator(leg={"refine": 0})
    with pytest.raises(ConfigError, match="pressure_map"):
        SoftFemSimulator(pressure_map={"real": [1]})
    with pytest.raises(ConfigError, match=r"top pressure at 343.5 sim kPa, but the refined leg .* above about 260"):
        SoftFemSimulator(leg={"refine": 2})
    refined = SoftFemSimulator(leg={"refine": 2}, pressure_map={"real": [10, 90], "sim": [20.61, 240]})
    assert refined.geom.refine == 2
    assert PressureMap()(np.array([10.0, 90.0, 0.0])).tolist() == pytest.approx([29.5, 343.5, 0.0])


def test_expert_gait_moves_and_sweeps(tiny_cache, tmp_path):
    out = sine_gait_distance(_sim(), BASELINE, _task(), 110.0, seconds=2.0)
    assert not out["unstable"] and np.isfinite(out["distance"]) and len(out["trace"]) == 20
    ctx = _ctx(tmp_path, _sim(), _task(1.0))
    algo = ExpertGait(phase_start=0, phase_stop=90, phase_step=90)
    algo.setup(ctx)
    while not algo.finished:
        algo.step(ctx)
    res = algo.result(ctx)
    assert res.extra["best_phase"] in (0.0, 90.0) and len(res.extra["sweep"]) == 2
    other = ExpertGait()
    other.load_state_dict(algo.state_dict())
    assert other.progress()[0] == 2
    algo.write_artifacts(ctx, res)
    assert (tmp_path / "phase_sweep.json").exists()


# -- SAC on a toy problem with a known optimum --------------------------------------------------



def _ctx(tmp_path, sim, task, seed=0):
    import coopt_soft_fem.plugin

    return RunContext(cfg=OmegaConf.create({}), space=_space(), simulator=sim, task=task, seed=seed,
                      np_rng=np.random.default_rng(seed), torch_gen=torch.Generator().manual_seed(seed),
                      run_dir=tmp_path, registry=Registry(plugins=[coopt_soft_fem.plugin], load_entry_points=False))


def test_sac_learns_design_dependent_actions(tmp_path):
    ctx = _ctx(tmp_path, BanditSim(), _task())
    trainer = SACTrainer(hidden=(64, 64), batch_size=64, learning_starts=100, buffer_size=5000, init_alpha=0.05)
    trainer.setup(ctx)
    designs = [(1, 1, 1, 0, 0, 0, 0, 0), (0, 1, 1, 1, 0, 0, 0, 0)]
    before = [trainer.evaluate(d) for d in designs]
    for _ in range(60):
        res = trainer.train(designs, 20)
    after = [trainer.evaluate(d) for d in designs]
    assert all(np.isfinite(res.design_returns))
    assert max(before) < -1.0  # an untrained policy sits near the middle of the range (~ -6)
    assert min(after) > -0.5  # the optimum is 0 and differs between the two designs
    # state round trip gives the same deterministic policy
    other = SACTrainer(hidden=(64, 64), batch_size=64, learning_starts=100, buffer_size=5000)
    other.setup(ctx)
    other.load_state_dict(trainer.state_dict())
    assert other.evaluate(designs[0]) == pytest.approx(after[0])


def test_sac_rejects_bad_settings():
    with pytest.raises(ConfigError):
        SACTrainer(gamma=1.5)
    with pytest.raises(ConfigError):
        SACTrainer(batch_size=10, buffer_size=5)


def test_gibbs_needs_finite_space():
    from coopt_soft_fem.gibbs import GibbsDistribution

    from coopt_core.design_space import BoxDesignSpace

    with pytest.raises(IncompatibleComponentsError):
        GibbsDistribution(BoxDesignSpace(["a"], [0], [1]))


class TestPlugin(PluginContract):
    plugin_name = "soft_fem"


def test_render_writes_frames_and_gait(tiny_cache, tmp_path):
    ctx = _ctx(tmp_path, _sim(control_period=0.2), _task(0.6))
    trainer = SACTrainer(hidden=(16,), batch_size=8, learning_starts=8, buffer_size=64)
    trainer.setup(ctx)
    out = trainer.render(BASELINE, str(tmp_path / "best"), seconds=0.6)
    files = sorted(p.name for p in (tmp_path / "best").iterdir())
    assert out and "gait.png" in files and sum(f.startswith("frame_") for f in files) == 4
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(tmp_path / "best" / "gait.mp4"))
    meta = next(reader)
    assert sum(1 for _ in reader) == 4 and meta["fps"] == 10  # 0.2-s frames at twice real time
