"""Devices: PPO and the GMM give the CPU numbers they gave before devices existed, on any device setting."""

from __future__ import annotations

import numpy as np
import torch
from coopt_rl.gym_env import GymBatchEnv
from coopt_rl.policy import GaussianMLPPolicy
from coopt_rl.ppo import PPO, PPOConfig
from rl_toys import SMALL_PPO, PointMass, make_ctx

from coopt_core.algorithms import CoOptimization
from coopt_core.batch import BatchStep, DesignBatchEnv
from coopt_core.testing.fingerprints import assert_fingerprint, needs_cuda

# Recorded on CPU at the commit before the device setting existed (d61c5d0), with fingerprint() below.
PINNED: dict[str, list[float]] = {
    "sampled_returns": [-9.417895410960355, -16.94161770495458, -26.269148224982015, -7.967629066792297,
        -18.694686609553823, -9.065125788986798, -7.5009651675139555, -8.584930434975798, -9.646885493157829,
        -14.463073878108725, -7.423834135488442, -15.492133408236997, -4.693935396522636, -25.720411258507944,
        -5.025429545445395, -9.179023120974742, -17.459512730843358, -6.582814218400346, -9.911516638264414,
        -4.792133143654924, -3.484191003109406, -9.649989062776147, -24.33481580764118, -12.063981818953872,
        -13.935677239046038, -26.086413732634814, -12.241443472077666, -1.174243400564699, -11.265749610243697,
        -16.148129967304502, -17.153773000330894, -4.068942362781437, -2.957379397803402, -1.506869856948752,
        -1.8878395982871023, -6.173989079942538, -17.08180793428969, -5.146906459645313, -2.0870537933686415,
        -6.843131964890322, -2.7250087178254434, -2.860844455783591, -2.62650911246352, -2.1129163790336962,
        -11.199683565753638, -6.505561558130338, -7.348828278850121, -7.761777267056487],
    "policy_loss": [-0.002616467156530966, -0.0029702863550484793, -0.006582677702681394, -0.007808240799931809,
        -0.019725261116400272, -0.007030130703060425],
    "value_loss": [0.5316994227468967, 0.5071400441229343, 0.5052260272204876, 0.6335305459797382,
        0.13443384040147066, 0.18952128197997808],
    "dist_loss": [-0.051463503742851135, -0.2880804180730919, 0.7138250785508029],
    "means": [0.8978234851309495, 0.24049543497211034, -0.09308422886010682, 0.7181563846436766,
        0.2800700312261031, 0.40410070699442846, -0.5180056102825682, -0.34730471022971765, 0.21568761926525576,
        -0.49102490041167823, 0.010547478164724206, -0.6499063034618665, -0.23434600999609181, 0.10084628630549633,
        0.0321842301408753, -0.24563725150110563],
    "log_std": [-0.009423012658292956, 0.02018151740333112, -0.008315407666464759, 0.0748647603720343,
        -0.02118440882008369, 0.04950638087518069, 0.0052159018620499455, -0.07224236748125627,
        -0.09743671845502723, -0.1373825221197027, -0.07442742488733145, -0.12208381160094864,
        -0.027722229237007495, -0.021152302385255232, -0.06655975269874803, -0.09460722407419327],
    "policy_sums": [0.06648287479765713, 2.367196320090443, 0.02897392399609089, -14.794805445242673,
        0.02680133283138275, -0.021158730145543814, -0.28029195324052125, -2.9497801510151476, -0.59135951846838,
        -11.264903668605257, -0.09257105737924576, 1.217530146241188, -0.5408480763435364, 1920.0002,
        0.023064942530764885, 0.3182685358619045],
}


def fingerprint(tmp_path, device: str | None = None, **component_devices: str | None) -> dict[str, list[float]]:
    """A short co-optimization of the toy (PPO + GMM): returns, losses and the final mixture.

    Args:
        device: The run's device (None: leave the context as built, the CPU).
        **component_devices: ``trainer=`` / ``distribution=`` device overrides.
    """
    trainer = {**SMALL_PPO, **({"device": component_devices["trainer"]} if "trainer" in component_devices else {})}
    dist = {"name": "gmm", "lr": 0.2, "seed": 0,
            **({"device": component_devices["distribution"]} if "distribution" in component_devices else {})}
    ctx = make_ctx(tmp_path, {"trainer": trainer, "distribution": dist}, seed=3)
    if device is not None:
        ctx.device = torch.device(device)
    algo = CoOptimization(total_steps=960, steps_per_iter=160, designs_per_iter=8, warmup_steps=320,
                          mode_steps=160, eval_episodes=2)
    algo.setup(ctx)
    out: dict[str, list[float]] = {"sampled_returns": [], "policy_loss": [], "value_loss": [], "dist_loss": []}
    while not algo.finished:
        m = algo.step(ctx)
        for key in out:
            if key in m:
                value = m[key]
                out[key] += [float(v) for v in np.ravel(value)]
    gmm = algo.distribution
    out["means"] = [float(v) for v in gmm.means.detach().cpu().reshape(-1)]
    out["log_std"] = [float(v) for v in gmm.log_std.detach().cpu().reshape(-1)]
    params = algo.trainer.controller.state_dict()
    out["policy_sums"] = [float(params[k].double().sum().cpu()) for k in sorted(params)]
    return out


def test_cpu_numbers_are_those_before_devices_existed(tmp_path):
    got = fingerprint(tmp_path)
    assert_fingerprint(got, PINNED)


def test_device_cpu_and_the_run_device_give_identical_numbers(tmp_path):
    default = fingerprint(tmp_path)
    assert fingerprint(tmp_path, device="cpu", trainer="cpu", distribution=None) == default


@needs_cuda
def test_cuda_gives_the_cpu_numbers_within_float_tolerance(tmp_path):
    cpu = fingerprint(tmp_path, device="cpu")
    cuda = fingerprint(tmp_path, device="cuda")
    assert_fingerprint(cuda, cpu, rtol=2e-3, atol=2e-3)


class _TensorBatch(DesignBatchEnv):
    """A batch whose observations, rewards and episode ends come back as torch tensors (as a batch that
    simulates on the device returns them), wrapping a numpy batch."""

    def __init__(self, inner: DesignBatchEnv) -> None:
        self.inner = inner
        self.designs, self.features = inner.designs, inner.features
        self.obs_mask, self.act_mask = inner.obs_mask, inner.act_mask

    def _reset(self, seed):
        return torch.as_tensor(self.inner.reset(seed))

    def _step(self, actions):
        st = self.inner.step(actions)
        return BatchStep(*(torch.as_tensor(x) for x in (st.obs, st.reward, st.terminated, st.truncated,
                                                        st.final_obs)), st.episodes)


def test_the_rollout_takes_tensors_from_the_batch_as_it_takes_numpy():
    def rollout(wrap: bool):
        env = GymBatchEnv(lambda: PointMass(horizon=7), n_envs=3, seed=0)
        learner = PPO(GaussianMLPPolicy(2, 1, 0, hidden=(8,), generator=torch.Generator().manual_seed(1)),
                      PPOConfig(n_steps=16), torch.Generator().manual_seed(0))
        learner.attach(_TensorBatch(env) if wrap else env, seed=0)
        ro, episodes = learner.collect(16)
        return ro, [(e.index, e.ret) for e in episodes], learner.update(ro)

    (ro_np, eps_np, m_np), (ro_t, eps_t, m_t) = rollout(False), rollout(True)
    assert eps_t == eps_np and m_t == m_np
    for key, value in vars(ro_np).items():
        assert torch.equal(getattr(ro_t, key), value), key
