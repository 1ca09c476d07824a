"""``mjwarp`` against ``mujoco``: the same models, the same task, the same numbers within float32 physics.

MuJoCo Warp computes in float32 and stops its Newton solver at a tolerance of 1e-6 (MuJoCo's C
engine: float64, 1e-8). One control step from the same state therefore agrees to about 1e-5,
which is what :func:`test_one_step_predictions_match_along_the_mujoco_trajectory` checks at every
one of 200 steps of a fixed action sequence, contacts included. Free-running trajectories then
drift apart exponentially (contacts make locomotion chaotic: a 1e-7 difference grows tenfold
about every 20 control steps for the Ant), so they are compared closely over their first steps and,
over all 200, by their returns and terminations. The task's own math (observations, rewards,
terminations) is checked separately: on the device it equals the CPU runner to rounding.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from coopt_mjwarp.device import view
from coopt_mjwarp.locomotion import DeviceLocomotion
from coopt_mjwarp.shard import MjwarpShard
from coopt_mujoco.shard import MujocoShard
from coopt_robot.locomotion import LocomotionRunner

STEPS = 200


def _actions(n_act: int, steps: int = STEPS, amplitude: float = 0.5) -> np.ndarray:
    """A fixed, smooth action sequence ``(steps, 1, n_act)``: phase-shifted sines of period 40 steps."""
    t = np.arange(steps)[:, None, None]
    return amplitude * np.sin(2 * np.pi * t / 40 + np.arange(n_act)[None, None, :])


def _copy_state(src: MujocoShard, dst: MjwarpShard) -> None:
    """Put world 0 of ``dst`` in the MuJoCo state of ``src``'s robot 0 (warm start included)."""
    d = src.compiled[0].data
    g = dst.groups[0]
    g.qpos[0] = torch.as_tensor(d.qpos)
    g.qvel[0] = torch.as_tensor(d.qvel)
    view(g.data.qacc_warmstart)[0] = torch.as_tensor(d.qacc_warmstart)
    g.time[0] = d.time


@pytest.mark.parametrize(("case", "obs_tol", "state_tol"),
                         [("hopper", 1e-3, 1e-5), ("ant", 1e-3, 1e-5), ("hexapod", 1e-3, 1e-5),
                          ("hexapod_field", None, 0.1)])
def test_one_step_predictions_match_along_the_mujoco_trajectory(case, obs_tol, state_tol, robot_cases) -> None:
    """On planes one step agrees to float32 solver accuracy; on height fields MuJoCo Warp makes its own
    contacts (more of them than MuJoCo: 10 against 6 for this hexapod at rest on the flat field), so
    there a joint can move a few hundredths of a radian differently in a step where a foot touches
    down; only positions are compared there, loosely."""
    robot, task = robot_cases[case]
    ref = LocomotionRunner(MujocoShard(), [robot], task, seed=[5])
    ours = LocomotionRunner(MjwarpShard("cpu"), [robot], task, seed=[5])
    np.testing.assert_allclose(ours.reset(), ref.reset(), atol=1e-6)
    actions = _actions(int(ref.n_act[0]))
    worst = 0.0
    for a in actions:
        _copy_state(ref.shard, ours.shard)
        obs_ref = ref.step(a)[0]
        obs = ours.step(a)[0]
        d = ref.shard.compiled[0].data
        g = ours.shard.groups[0]
        worst = max(worst, float(np.abs(g.qpos[0].numpy() - d.qpos).max()))
        if obs_tol is not None:
            np.testing.assert_allclose(obs, obs_ref, atol=obs_tol)
    assert worst < state_tol, worst


@pytest.mark.parametrize("case", ["hopper", "ant", "hexapod"])
def test_free_trajectories_match_mujoco(case, robot_cases) -> None:
    robot, task = robot_cases[case]
    ref = LocomotionRunner(MujocoShard(), [robot], task, seed=[5])
    ours = LocomotionRunner(MjwarpShard("cpu"), [robot], task, seed=[5])
    ref.reset()
    ours.reset()
    actions = _actions(int(ref.n_act[0]))
    returns = np.zeros(2)
    first_end = [None, None]
    for s, a in enumerate(actions):
        out_ref, out = ref.step(a), ours.step(a)
        returns += [out_ref[1][0], out[1][0]]
        for k, o in enumerate((out_ref, out)):
            if first_end[k] is None and o[2][0]:
                first_end[k] = s
        if s < 20:
            np.testing.assert_allclose(ours.state.q, ref.state.q, atol=2e-3)
            np.testing.assert_allclose(ours.state.torso_pos, ref.state.torso_pos, atol=1e-3)
    assert first_end[0] == first_end[1] or abs(first_end[0] - first_end[1]) <= 2, first_end
    np.testing.assert_allclose(returns[1], returns[0], rtol=0.05, atol=2.0)


def test_device_task_math_equals_the_cpu_runner(robot_cases) -> None:
    """Observations, rewards, terminations and resets on the device equal the CPU runner's over the same engine."""
    robots = [robot_cases["hopper"][0]] * 2 + [robot_cases["ant"][0]]
    task = robot_cases["ant"][1]
    cpu = LocomotionRunner(MjwarpShard("cpu"), robots, task, seed=[1, 2, 3])
    dev = DeviceLocomotion(MjwarpShard("cpu"), robots, task, seed=[1, 2, 3])
    np.testing.assert_array_equal(dev.reset(), cpu.reset())
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(60):
        a = rng.uniform(-1, 1, (3, cpu.jmask.shape[1]))
        (obs, *rest), (obs_cpu, *rest_cpu) = dev.step(a), cpu.step(a)
        roll = obs[:, 6] - obs_cpu[:, 6]  # upside down, roll is +-pi from the sign of a rounded zero
        obs[:, 6] = obs_cpu[:, 6] + (roll + np.pi) % (2 * np.pi) - np.pi
        obs[:, 1] = np.where(np.abs(obs[:, 1]) < 1e-6, obs_cpu[:, 1], obs[:, 1])
        np.testing.assert_allclose(obs, obs_cpu, atol=1e-6)
        for x, y in zip(rest, rest_cpu):
            np.testing.assert_allclose(x, y, atol=1e-7)
        done = np.flatnonzero(cpu.steps % 25 == 0)
        if len(done):
            resets += 1
            np.testing.assert_array_equal(dev.reset(done), cpu.reset(done))
    assert resets >= 2


def test_incline_one_step_matches_mujoco(robot_cases) -> None:
    """The 5-degree incline is a tilted plane: one step agrees as closely as on level ground."""
    from coopt_robot.locomotion import LocomotionTask

    robot = robot_cases["ant"][0]
    task = LocomotionTask(terrain="incline")
    ref = LocomotionRunner(MujocoShard(), [robot], task, seed=[5])
    ours = LocomotionRunner(MjwarpShard("cpu"), [robot], task, seed=[5])
    np.testing.assert_allclose(ours.reset(), ref.reset(), atol=1e-6)
    for a in _actions(int(ref.n_act[0]), steps=60):
        _copy_state(ref.shard, ours.shard)
        np.testing.assert_allclose(ours.step(a)[0], ref.step(a)[0], atol=1e-3)
    assert ref.state.torso_pos[0, 2] > 0.2  # standing on the slope, not through it


@pytest.mark.parametrize("terrain", ["gaps", "walls"])
def test_height_fields_and_the_height_scan_on_the_device(terrain, robot_cases) -> None:
    """Gaps and walls are MuJoCo height fields in MuJoCo Warp too; the device's height scan equals the CPU one."""
    from coopt_grammar.task import NlimbLocomotionTask

    robot = robot_cases["hexapod"][0]
    task = NlimbLocomotionTask(terrain=terrain, terrain_params={"seed": 2})
    assert task.height_scan
    cpu = LocomotionRunner(MjwarpShard("cpu"), [robot, robot], task, seed=[1, 2])
    dev = DeviceLocomotion(MjwarpShard("cpu"), [robot, robot], task, seed=[1, 2])
    np.testing.assert_allclose(dev.reset(), cpu.reset(), atol=1e-6)
    first = 8 + 2 * int(dev.n_act[0]) + int(dev.n_feet[0])
    scan = slice(first, first + dev.n_scan)
    for a in _actions(int(cpu.n_act[0]), steps=30):
        a = np.repeat(a, 2, axis=0)
        obs, obs_cpu = dev.step(a)[0], cpu.step(a)[0]
        np.testing.assert_allclose(obs[:, scan], obs_cpu[:, scan], atol=1e-6)
        assert np.isfinite(obs).all()
    assert np.ptp(obs[:, scan]) > 0.0
