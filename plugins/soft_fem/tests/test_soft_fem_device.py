"""Devices: SAC and the Gibbs distribution give the CPU numbers they gave before devices existed."""

from __future__ import annotations

import numpy as np
import torch
from coopt_soft_fem.space import SoftCrawlerSpace
from coopt_soft_fem.task import CrawlTask
from omegaconf import OmegaConf
from soft_toys import BanditSim

from coopt_core.registry import Registry
from coopt_core.run_context import RunContext
from coopt_core.testing.fingerprints import assert_fingerprint, needs_cuda

# Recorded on CPU at the commit before the device setting existed (d61c5d0), with fingerprint() below.
PINNED: dict[str, list[float]] = {
    "returns": [-19.093116020267406, -11.916461768231999, -8.80331492324552, -14.974817309900045,
        -13.9624461648157, -7.6065721977242235, -14.352428741257874, -10.292673042211415, -9.883087755691319,
        -6.626099456027787, -14.183818093538193, -13.666840662316279, -5.105409414142584, -10.907457865889318,
        -19.750150032327163, -16.325003065478313, -10.762621753565053, -11.653731910306316, -11.890176559986848,
        -12.508079365273153, -13.7038636542521, -7.1092984243641935, -10.608336249934261, -12.860087141755086],
    "q_loss": [17.389528274536133, 11.153520584106445, 4.504838943481445, 6.263974189758301, 2.6449575424194336,
        2.7916855812072754],
    "pi_loss": [-0.18443280458450317, 0.5320677161216736, 2.4237842559814453, 2.1755714416503906,
        2.5062992572784424, 2.888352870941162],
    "log_prob": [-8.84965705871582, -8.84965705871582, -8.84965705871582, -8.84965705871582, -8.84965705871582,
        -8.84965705871582, -8.84965705871582, -8.84965705871582, -8.84965705871582, -8.84965705871582,
        -8.84965705871582, -8.84965705871582, -8.84793472290039, -8.84793472290039, -8.84793472290039,
        -8.84793472290039, -8.847359657287598, -8.847359657287598, -8.847359657287598, -8.847359657287598,
        -8.846784591674805, -8.846784591674805, -8.846784591674805, -8.846784591674805],
    "probs_top": [0.00014392630972941855, 0.00014392630972941855, 0.00014392630972941855, 0.00014392630972941855,
        0.00014392630972941855, 0.00014392630972941855, 0.00014392630972941855, 0.00014392630972941855],
    "evaluate": [-1.9101728429575524],
    "policy_sums": [1.512913029640913, 7.001081260095816, -0.014741554507054389, -1.4285568510531448,
        -0.1900236220099032, -0.20026044236146845],
}




def fingerprint(tmp_path, device: str | None = None, **component_devices: str | None) -> dict[str, list[float]]:
    """SAC on a bandit with designs drawn from the Gibbs distribution: returns, losses, probabilities, weights.

    Args:
        device: The run's device (None: leave the context as built, the CPU).
        **component_devices: ``trainer=`` / ``distribution=`` device overrides.
    """
    import coopt_soft_fem.plugin

    def node(name: str, group: str, **params):
        return {"name": name, **params, **({"device": component_devices[group]} if group in component_devices else {})}

    cfg = {"trainer": node("sac", "trainer", hidden=[32, 32], batch_size=16, learning_starts=20, buffer_size=500),
           "distribution": node("gibbs", "distribution", decay_start=40, decay_end=200)}
    space, task = SoftCrawlerSpace(), CrawlTask(episode_seconds=2.0)
    space.name, task.name = "soft_crawler", "crawl"
    ctx = RunContext(cfg=OmegaConf.create(cfg), space=space, simulator=BanditSim(), task=task, seed=5,
                     np_rng=np.random.default_rng(5), torch_gen=torch.Generator().manual_seed(5), run_dir=tmp_path,
                     registry=Registry(plugins=[coopt_soft_fem.plugin], load_entry_points=False))
    if device is not None:
        ctx.device = torch.device(device)
    trainer, dist = ctx.make("trainer"), ctx.make("distribution", space=space)
    trainer.setup(ctx)
    out: dict[str, list[float]] = {"returns": [], "q_loss": [], "pi_loss": [], "log_prob": []}
    steps = 0
    for _ in range(6):
        designs, logp = dist.sample(4, ctx.torch_gen)
        res = trainer.train(designs, 20)
        steps += res.env_steps
        dist.update(designs, res.design_returns)
        dist.on_env_steps(steps)
        out["returns"] += [float(r) for r in res.design_returns]
        out["log_prob"] += [float(v) for v in logp.cpu()]
        out["q_loss"] += [res.metrics.get("q_loss", 0.0)]
        out["pi_loss"] += [res.metrics.get("pi_loss", 0.0)]
    out["probs_top"] = sorted(float(p) for p in dist.probs().cpu())[-8:]
    out["evaluate"] = [trainer.evaluate(space.default(), 1, seed=0)]
    params = trainer.controller.state_dict()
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
