"""Devices: the grammar distribution and the morphology transformer give the CPU numbers they gave before
devices existed (the CLI smoke run's pinned returns in test_trainer.py cover PPO with both)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import yaml
from coopt_grammar.autoregressive import GrammarTransformerDistribution
from coopt_grammar.space import GrammarDesignSpace, HexapodGrammarSpace
from coopt_grammar.testing import TINY
from coopt_grammar.transformer_policy import MorphologyTransformerPolicy, build_layout

from coopt_core.testing.fingerprints import assert_fingerprint, needs_cuda

pytest.importorskip("coopt_robot")

# Recorded on CPU at the commit before the device setting existed (d61c5d0), with fingerprint() below.
PINNED: dict[str, list[float]] = {
    "log_prob": [-2.83126163482666, -3.2005538940429688, -2.486722230911255, -2.805762529373169,
        -3.572230339050293, -2.805762529373169, -3.283515214920044, -2.762770652770996, -3.9300475120544434,
        -1.2942380905151367, -2.037271499633789, -2.4383623600006104, -3.482910633087158, -3.376845359802246,
        -2.296961784362793, -2.296961784362793, -3.055147647857666, -2.0091333389282227, -2.0091333389282227,
        -2.7009315490722656, -3.4427406787872314, -3.2092783451080322, -1.480130672454834, -1.480130672454834,
        -1.744109034538269, -3.419102907180786, -1.9578025341033936, -2.4299755096435547, -2.175431728363037,
        -3.2222249507904053, -1.9578025341033936, -4.312918663024902],
    "dist_loss": [-0.132353276014328, -0.17024153470993042, -0.05219060927629471, -0.1295579969882965],
    "designs": [6.0, 10.0, 7.0, 11.0, 13.0, 11.0, 5.0, 2.0, 19.0, 7.0, 6.0, 11.0, 14.0, 4.0, 1.0, 1.0, 14.0, 6.0,
        6.0, 5.0, 9.0, 19.0, 7.0, 7.0, 7.0, 9.0, 11.0, 19.0, 15.0, 18.0, 11.0, 1.0],
    "entropy": [2.449005126953125],
    "mean": [-0.013172882230719551, -0.011733158360584639, -0.007440580317052081, -0.013199073713622056,
        -0.010031542362412438, -0.01153455756866606],
    "value": [0.10278615355491638, 0.10541052371263504, 0.1106734648346901, 0.10411980748176575,
        0.10766495764255524, 0.10917978733778],
    "act": [-1.7665707506239414, -1.9050730876624584, 3.5318149998784065, 0.7415231298655272, -1.2207367848604918,
        2.6664295566733927],
}


def fingerprint(device: str | None = None) -> dict[str, list[float]]:
    """Sample-and-update rounds of the distribution on a tiny grammar; transformer outputs on hexapods.

    Args:
        device: Both components' ``device`` (None: leave it out, the CPU).
    """
    on = {} if device is None else {"device": device}
    space = GrammarDesignSpace(yaml.safe_load(TINY))
    dist = GrammarTransformerDistribution(space, d_model=16, seed=3, lr=0.01, max_grad_norm=1.0, **on)
    gen = torch.Generator().manual_seed(0)
    out: dict[str, list[float]] = {"log_prob": [], "dist_loss": [], "designs": []}
    for _ in range(4):
        designs, logp = dist.sample(8, gen)
        returns = [float(len(d.preorder())) for d in designs]
        out["dist_loss"].append(dist.update(designs, returns)["dist_loss"])
        out["log_prob"] += [float(v) for v in logp.cpu()]
        out["designs"] += [float(space.index(d)) for d in designs]
    out["entropy"] = [dist.entropy()]

    hexapods = HexapodGrammarSpace()
    designs = hexapods.sample(6, np.random.default_rng(0))
    obs_dim = max(build_layout(hexapods, d).obs_size for d in designs) + 3
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        pol = MorphologyTransformerPolicy("hexapod", obs_dim=obs_dim, act_dim=hexapods.max_actuators(),
                                          feat_dim=hexapods.feature_dim, d_model=32, embed=16, hidden=32)
    pol.to(torch.device("cpu") if device is None else torch.device(device))
    obs = torch.tensor(np.random.default_rng(1).normal(size=(len(designs), obs_dim)), dtype=torch.float32)
    feats = torch.tensor(np.stack([hexapods.features(d) for d in designs]))
    with torch.no_grad():
        mean, value = pol(pol.inputs(obs, feats).to(pol.log_std.device))
    out["mean"] = [float(v) for v in mean.cpu().double().sum(-1)]  # one number per design
    out["value"] = [float(v) for v in value.cpu()]
    act = pol.act(obs, feats, deterministic=False, generator=torch.Generator().manual_seed(2))
    out["act"] = [float(v) for v in act.double().sum(-1)]
    return out


def test_cpu_numbers_are_those_before_devices_existed():
    got = fingerprint()
    assert_fingerprint(got, PINNED)


def test_device_cpu_gives_identical_numbers():
    assert fingerprint("cpu") == fingerprint()


@needs_cuda
def test_cuda_gives_the_cpu_numbers_within_float_tolerance():
    cpu, cuda = fingerprint("cpu"), fingerprint("cuda")
    assert cuda["designs"] == cpu["designs"]  # the same draws from the same CPU generator
    assert_fingerprint(cuda, cpu, rtol=1e-4, atol=1e-5)
