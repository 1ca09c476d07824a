"""Devices: end-to-end beacon training gives the CPU numbers it gave before devices existed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from coopt_core.config import compose_run_config
from coopt_core.registry import Registry
from coopt_core.runner import Run
from coopt_core.testing.fingerprints import assert_fingerprint, needs_cuda

# Recorded on CPU at the commit before the device setting existed (d61c5d0), with fingerprint() below.
PINNED: dict[str, list[float]] = {
    "loss": [0.3095389559864998, 0.13543339520692826, 0.11091023609042168],
    "expected_beacons": [10.14080810546875, 9.0, 9.0],
    "w": [-0.021888021379709244, 0.04146035760641098, -0.05707888677716255, -0.06278494000434875,
        0.06659263372421265, -0.041292596608400345, -0.09133506566286087, -0.06333927065134048,
        0.054206956177949905, -0.01893753558397293, -0.08955054730176926, 0.09407336264848709, -0.0391702875494957,
        0.10152676701545715, -0.034374725073575974, 0.0351402573287487, -0.03711060434579849, -0.02684478461742401,
        -0.014170444570481777, -0.022367382422089577, 0.03607003763318062, -0.041443221271038055,
        -0.03373849019408226, 0.05746237188577652, 0.055966127663850784, -0.050324998795986176,
        -0.007025767117738724, 0.08298742771148682, 0.014393077231943607, -0.014814473688602448,
        0.058083634823560715, -0.06596848368644714, 0.020452840253710747, 0.11559595167636871, 0.05082615837454796,
        -0.08475950360298157, 0.10766381025314331, -0.016307946294546127, -0.044590793550014496,
        0.025859268382191658, 0.07880479097366333, -0.07563762366771698, -0.02101689763367176,
        -0.059056032449007034, 0.08193623274564743, 0.05466531589627266, -0.03732268512248993,
        0.024959901347756386, 0.06572957336902618, -0.02508292719721794, 0.00813887920230627, 0.09421961009502411,
        -0.008601292036473751, -0.032003484666347504, 0.09240733087062836, -0.02865036204457283,
        0.015996301546692848, 0.07253985852003098, -0.0571223683655262, -0.020754195749759674],
    "score": [-0.3565521685397921],
}


@pytest.fixture(scope="module")
def registry() -> Registry:
    return Registry()


def fingerprint(registry: Registry, run_dir: Path, map_path: Path, *overrides: str) -> dict[str, list[float]]:
    """A short ``end_to_end`` run on a one-room map: losses per step, the allocation weights, the test RMSE."""
    over = ["+space=beacon_grid", "budget=smoke", "threads=1", "progress=false", f"space.map={map_path}",
            "space.channels=2", "space.grid=[5,4]", "task.test_spacing=100", "controller.blocks=1",
            "controller.width=32", "algorithm.batch_size=64", "algorithm.chunk=10", "algorithm.iterations=30",
            *overrides]
    result = Run(compose_run_config(over, registry), run_dir, registry).execute()
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    from coopt_core.checkpoint import load_tensors

    state = load_tensors(run_dir / "checkpoints" / "state.pt")["algorithm"]
    return {"loss": [r["loss"] for r in rows], "expected_beacons": [r["expected_beacons"] for r in rows],
            "w": [float(v) for v in state["dist"]["w"].reshape(-1)], "score": [float(result.best_score)]}


@pytest.mark.parametrize("overrides", [(), ("device=cpu", "algorithm.device=cpu")], ids=["run-device", "cpu"])
def test_cpu_numbers_are_those_before_devices_existed(registry, tmp_path, room_map, overrides):
    got = fingerprint(registry, tmp_path / "run", room_map, *overrides)
    assert_fingerprint(got, PINNED)


@needs_cuda
def test_cuda_gives_the_cpu_numbers_within_float_tolerance(registry, tmp_path, room_map):
    cpu = fingerprint(registry, tmp_path / "cpu", room_map, "device=cpu")
    cuda = fingerprint(registry, tmp_path / "cuda", room_map, "device=cuda")
    assert_fingerprint(cuda, cpu, rtol=1e-3, atol=1e-4)
