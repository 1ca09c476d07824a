"""PPO: learning on a small control task, GAE, normalizers, resumable state."""

from __future__ import annotations

import numpy as np
import torch
from coopt_rl.gym_env import GymBatchEnv, evaluate_gym, train_gym
from coopt_rl.normalizer import RunningMeanStd
from coopt_rl.policy import GaussianMLPPolicy
from coopt_rl.ppo import PPO, PPOConfig, gae
from rl_toys import SMALL_PPO, PointMass, ToySim, make_ctx

from coopt_core.algorithm import Algorithm
from coopt_core.batch import SerialDesignBatchEnv


def test_ppo_solves_point_mass_in_seconds():
    policy0 = GaussianMLPPolicy(2, 1, 0)
    untrained = evaluate_gym(policy0, PointMass, episodes=16)
    res = train_gym(PointMass, 20_000, n_envs=8, seed=0, n_steps=64, threads=1)  # the default 3 x 128 policy
    trained = evaluate_gym(res.learner.policy, PointMass, episodes=16)
    # doing nothing scores about -16.7; braking into the origin scores above -3
    assert untrained < -10
    assert trained > -4.0, (untrained, trained)
    assert res.env_steps == 20_000 and res.curve[-1][1] > res.curve[0][1]


def test_gae_matches_the_direct_sum_of_discounted_td_errors():
    rng = np.random.default_rng(0)
    T, N, gamma, lam = 9, 3, 0.9, 0.8
    rewards, values = rng.normal(size=(T, N)), rng.normal(size=(T + 1, N))
    dones = np.zeros((T, N))
    dones[[2, 6], 0] = 1.0
    dones[4, 2] = 1.0
    adv = gae(*(torch.as_tensor(x) for x in (rewards, values, dones)), gamma, lam).numpy()
    for i in range(N):
        for t in range(T):
            total, discount = 0.0, 1.0
            for k in range(t, T):  # A_t = sum_l (gamma lam)^l delta_{t+l}, stopping at the episode's end
                nonterminal = 1.0 - dones[k, i]
                delta = rewards[k, i] + gamma * values[k + 1, i] * nonterminal - values[k, i]
                total += discount * delta
                if not nonterminal:
                    break
                discount *= gamma * lam
            assert abs(adv[t, i] - total) < 1e-9


def test_rollout_bootstraps_truncations_and_reports_episodes():
    env = GymBatchEnv(lambda: PointMass(horizon=7), n_envs=3, seed=0)
    cfg = PPOConfig(n_steps=16, norm_reward=False, gamma=0.9, gae_lambda=0.8)
    learner = PPO(GaussianMLPPolicy(2, 1, 0, hidden=(8,)), cfg, torch.Generator().manual_seed(0))
    learner.attach(env, seed=0)
    ro, episodes = learner.collect(16)
    assert len(episodes) == 3 * 2 and all(e.length == 7 for e in episodes)
    np.testing.assert_allclose(ro.returns.numpy(), (ro.advantages + ro.values).numpy(), rtol=1e-6)
    # stored log-probabilities are those of the stored actions under the collecting policy
    with torch.no_grad():
        mean = learner.policy.actor(ro.inputs)
        logp = learner.policy.log_prob(mean, ro.actions, ro.act_mask)
    np.testing.assert_allclose(logp.numpy(), ro.logp.numpy(), atol=1e-5)


def test_running_mean_std_matches_numpy_with_masks():
    rms = RunningMeanStd(3, epsilon=0.0)
    rng = np.random.default_rng(0)
    data = [rng.normal(2.0, 3.0, size=(50, 3)) for _ in range(4)]
    masks = [rng.random((50, 3)) > 0.3 for _ in range(4)]
    for x, m in zip(data, masks):
        rms.update(torch.as_tensor(x), torch.as_tensor(m))
    allx, allm = np.concatenate(data), np.concatenate(masks)
    for j in range(3):
        col = allx[allm[:, j], j]
        assert abs(float(rms.mean[j]) - col.mean()) < 1e-9
        assert abs(float(rms.var[j]) - col.var()) < 1e-9


def test_trainer_state_dict_resumes_exactly(tmp_path):
    def run(split: bool):
        ctx = make_ctx(tmp_path, {"trainer": SMALL_PPO}, seed=1)
        trainer = ctx.make("trainer")
        trainer.setup(ctx)
        designs = ctx.space.sample(4, np.random.default_rng(0))
        trainer.train(designs, 160)
        if split:  # a fresh trainer from the checkpointed state, as `coopt resume` does
            state = trainer.state_dict()
            gen_state = ctx.torch_gen.get_state()
            rng_state = ctx.np_rng.bit_generator.state
            ctx = make_ctx(tmp_path, {"trainer": SMALL_PPO}, seed=1)
            trainer = ctx.make("trainer")
            trainer.setup(ctx)
            trainer.load_state_dict(state)
            ctx.torch_gen.set_state(gen_state)
            ctx.np_rng.bit_generator.state = rng_state
        designs2 = ctx.space.sample(4, np.random.default_rng(1))
        res = trainer.train(designs2, 160)
        return trainer.controller.state_dict(), res

    a, ra = run(False)
    b, rb = run(True)
    diffs = {key: float((a[key].double() - b[key].double()).abs().max()) for key in a}
    assert max(diffs.values()) == 0.0, diffs
    np.testing.assert_array_equal(ra.design_returns, rb.design_returns)
    assert ra.env_steps == 160 and np.isfinite(ra.design_returns).all()


def test_trainer_evaluates_and_keeps_episodes_for_repeated_designs(tmp_path):
    ctx = make_ctx(tmp_path, {"trainer": SMALL_PPO})
    trainer = ctx.make("trainer")
    trainer.setup(ctx)
    design = ctx.space.default()
    trainer.train([design] * 2, 20)
    env = trainer.env
    trainer.train([design] * 2, 20)
    assert trainer.env is env  # same designs: episodes continue
    trainer.train([ctx.space.sample(1, ctx.np_rng)[0]] * 2, 20)
    assert trainer.env is not env
    score = trainer.evaluate(design, episodes=3, seed=0)
    assert np.isfinite(score) and score < 0


def test_trainer_renders_a_video_where_the_batch_can_render(tmp_path):
    class FramedBatch(SerialDesignBatchEnv):
        def _render(self, index, width, height):
            frame = np.zeros((height, width, 3), np.uint8)
            col = int((np.clip(self.envs[index].x, -2, 2) + 2) / 4 * (width - 1))
            frame[:, col] = 255
            return frame

    class RenderSim(ToySim):
        def _make_batch(self, space, designs, task, seed):
            return FramedBatch([PointMass(20) for _ in designs], designs, [space.features(d) for d in designs], seed)

    ctx = make_ctx(tmp_path, {"trainer": SMALL_PPO})
    ctx.simulator = RenderSim()
    trainer = ctx.make("trainer")
    trainer.setup(ctx)
    out = trainer.render(ctx.space.default(), str(tmp_path / "best"), seconds=1.0)
    assert out is not None and (tmp_path / "best.mp4").stat().st_size > 0
    # an algorithm's end-of-run rendering follows the run-level `render`
    assert Algorithm.render_best(ctx, trainer, ctx.space.default()) == str(tmp_path / "designs" / "best.mp4")
    (tmp_path / "designs" / "best.mp4").unlink()
    ctx.cfg.render = False
    assert Algorithm.render_best(ctx, trainer, ctx.space.default()) is None
    assert not list((tmp_path / "designs").glob("best.*"))
    ctx.simulator = ToySim()  # its batches cannot render: nothing written
    assert trainer.render(ctx.space.default(), str(tmp_path / "none"), seconds=1.0) is None


def test_out_of_range_hyperparameters_name_the_range():
    import pytest

    from coopt_core.errors import ConfigError

    for kwargs, fragment in [({"lr": -1.0}, "trainer.lr=-1.0 is out of range for 'ppo': it must be > 0."),
                             ({"gamma": 1.0}, "trainer.gamma=1.0 is out of range for 'ppo': it must be in [0, 1)."),
                             ({"clip": float("nan")}, "trainer.clip=nan")]:
        with pytest.raises(ConfigError) as info:
            PPOConfig(**kwargs)
        assert fragment in str(info.value)
