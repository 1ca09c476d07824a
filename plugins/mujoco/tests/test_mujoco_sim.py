"""The ``mujoco`` simulator: compilation, env contract, batches, rendering, instability."""

from __future__ import annotations

import os
import time

os.environ.setdefault("MUJOCO_GL", "osmesa")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from coopt_mujoco.compile import SpecCache, compile_robot  # noqa: E402
from coopt_mujoco.simulator import MujocoSimulator  # noqa: E402
from coopt_roboschool.spaces import AntSpace, HopperSpace, WalkerSpace  # noqa: E402
from coopt_robot.locomotion import LocomotionTask  # noqa: E402
from coopt_robot.terrain import gaps  # noqa: E402

from coopt_core.testing import EpisodicSimulatorContract, PluginContract  # noqa: E402


def named(obj, name):
    obj.name = name
    return obj


class TestContractHopper(EpisodicSimulatorContract):
    def make_simulator(self):
        return named(MujocoSimulator(workers=1), "mujoco")

    def make_space(self):
        return named(HopperSpace(), "hopper")

    def make_task(self):
        return named(LocomotionTask(), "locomotion")


class TestPlugin(PluginContract):
    plugin_name = "mujoco"


@pytest.mark.parametrize("cls", [HopperSpace, WalkerSpace, AntSpace])
def test_default_and_extreme_designs_compile_and_step(cls) -> None:
    space = cls()
    for design in (space.default(), space.low, space.high):
        c = compile_robot(space.to_robot(design))
        assert c.model.nu == space.to_robot(design).num_actuators
        mujoco.mj_step(c.model, c.data, 10)
        assert np.all(np.isfinite(c.data.qpos))


def test_same_topology_rebuild_reuses_the_spec_and_matches_xml() -> None:
    space = AntSpace()
    cache = SpecCache()
    robots = [space.to_robot(d) for d in space.sample(5, np.random.default_rng(0))]
    for r in robots:
        c = cache.compile(r)
        ref = mujoco.MjModel.from_xml_string(r.to_mjcf())
        np.testing.assert_allclose(c.model.body_mass, ref.body_mass, rtol=1e-9)
        np.testing.assert_allclose(c.model.body_inertia, ref.body_inertia, rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(c.model.geom_size, ref.geom_size, atol=1e-9)
        np.testing.assert_allclose(c.model.jnt_range, ref.jnt_range, atol=1e-9)
    assert len(cache._specs) == 1
    t = time.perf_counter()
    for r in robots:
        cache.compile(r)
    assert (time.perf_counter() - t) / len(robots) < 0.05  # generous bound on a shared machine


def test_malformed_descriptions_are_rejected_with_the_element_named() -> None:
    """compile does not re-validate, but every bad description still fails with a clear design error."""
    import dataclasses

    from coopt_core.errors import InvalidDesignError

    space = HopperSpace()
    good = space.to_robot(space.default())
    cache = SpecCache()
    cache.compile(good)

    def with_torso_geom(**changes):
        geom = dataclasses.replace(good.root.geoms[0], **changes)
        return dataclasses.replace(good, root=dataclasses.replace(good.root, geoms=[geom, *good.root.geoms[1:]]))

    # the same topology as a cached spec (NaN or negative numbers), and a new one (unknown geom type)
    for bad, words in ((with_torso_geom(size=(float("nan"),)), "finite"),
                       (with_torso_geom(size=(-0.05,)), "positive"),
                       (with_torso_geom(type="cone"), "cone")):
        with pytest.raises(InvalidDesignError, match=words):
            cache.compile(bad)
    with pytest.raises(InvalidDesignError, match="density"):  # a NaN mass
        cache.compile(with_torso_geom(density=float("nan")))
    # MuJoCo's compiler accepts a NaN joint damping (the model would diverge); the finiteness check does not
    thigh = good.root.children[0]
    bad_joint = dataclasses.replace(thigh, joint=dataclasses.replace(thigh.joint, damping=float("nan")))
    bad = dataclasses.replace(good, root=dataclasses.replace(good.root, children=[bad_joint, *good.root.children[1:]]))
    with pytest.raises(InvalidDesignError, match="damping|non-finite"):
        cache.compile(bad)
    assert np.isfinite(cache.compile(good).model.body_mass).all()


def test_heightfield_terrain_builds() -> None:
    c = compile_robot(HopperSpace().to_robot(HopperSpace().default()), terrain=gaps(seed=0))
    assert c.model.nhfield == 1
    hf = c.model.hfield_data.reshape(c.model.hfield_nrow[0], c.model.hfield_ncol[0])
    assert hf.min() == 0.0 and hf.max() == pytest.approx(1.0)


def test_batch_of_heterogeneous_designs_pads_and_reports_episodes() -> None:
    sim = named(MujocoSimulator(workers=2, executor="process"), "mujoco")
    task = named(LocomotionTask(max_steps=15), "locomotion")
    space = named(AntSpace(), "ant")
    designs = space.sample(4, np.random.default_rng(1))
    batch = sim.make_batch(space, designs, task, seed=0)
    try:
        assert batch.executor.num_workers == 2
        obs = batch.reset()
        assert obs.shape == (4, 28) and batch.act_mask.all()
        episodes = []
        for _ in range(16):
            res = batch.step(np.zeros((4, 8)))
            episodes += res.episodes
        assert {e.index for e in episodes} == {0, 1, 2, 3}
        assert all(e.length <= 15 for e in episodes)
    finally:
        batch.close()


def test_inline_and_process_batches_agree() -> None:
    task = named(LocomotionTask(max_steps=50), "locomotion")
    space = named(HopperSpace(), "hopper")
    designs = space.sample(3, np.random.default_rng(2))
    outs = []
    for workers, ex in ((1, "inline"), (2, "process")):
        b = named(MujocoSimulator(workers=workers, executor=ex), "mujoco").make_batch(space, designs, task, seed=5)
        rng = np.random.default_rng(0)
        b.reset()
        outs.append(np.stack([b.step(rng.uniform(-1, 1, (3, 3))).obs for _ in range(5)]))
        b.close()
    # each design draws its reset noise from its own seed: one shard or two, the numbers are the same
    assert outs[0].shape == outs[1].shape and np.all(np.isfinite(outs[1]))
    np.testing.assert_array_equal(outs[0], outs[1])


def test_rendered_frame_is_not_blank() -> None:
    sim = named(MujocoSimulator(width=64, height=48), "mujoco")
    space = named(HopperSpace(), "hopper")
    env = sim.make_env(space, space.default(), named(LocomotionTask(), "locomotion"))
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.shape == (48, 64, 3) and frame.std() > 2.0


def test_instability_ends_the_episode_with_a_flag() -> None:
    space = named(HopperSpace(), "hopper")
    env = named(MujocoSimulator(), "mujoco").make_env(space, space.default(), named(LocomotionTask(), "locomotion"))
    env.reset(seed=0)
    c = env.unwrapped.runner.shard.compiled[0]
    c.data.qvel[:] = 1e12  # a diverged state
    obs, reward, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
    assert info["unstable"] and term and reward == 0.0 and np.all(np.isfinite(obs))
    obs, _ = env.reset()
    assert np.all(np.isfinite(obs))
    env.close()


def test_default_hopper_falls_without_control_and_earns_alive_bonus_first() -> None:
    space = named(HopperSpace(), "hopper")
    env = named(MujocoSimulator(), "mujoco").make_env(space, space.default(), named(LocomotionTask(), "locomotion"))
    env.reset(seed=0)
    rewards, done = [], False
    for _ in range(400):
        _, r, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
        rewards.append(info["reward_terms"]["alive"])
        if term:
            done = True
            break
    env.close()
    assert rewards[0] == 1.0 and done and rewards[-1] == -1.0


def test_rollout_and_thread_shards_match_the_loop_shard() -> None:
    """Threads step exactly as the loop; mujoco.rollout the same states up to solver warm starts."""
    task = named(LocomotionTask(max_steps=1000), "locomotion")
    space = named(AntSpace(), "ant")
    designs = space.sample(3, np.random.default_rng(3)) + [space.default()]
    hopper = named(HopperSpace(), "hopper")
    outs = {}
    for ex, workers in (("rollout", 1), ("inline", 1), ("threads", 3), ("rollout", 3)):
        b = named(MujocoSimulator(workers=workers, executor=ex), "mujoco").make_batch(space, designs, task, seed=1)
        obs0 = b.reset()
        rng = np.random.default_rng(0)
        traj = [obs0] + [b.step(rng.uniform(-1, 1, (4, 8))).obs for _ in range(10)]
        outs[ex if workers == 1 or ex == "threads" else ex + str(workers)] = np.stack(traj)
        b.close()
    np.testing.assert_allclose(outs["rollout"][0], outs["inline"][0])  # same reset noise and initial state
    np.testing.assert_allclose(outs["rollout"], outs["inline"], atol=1e-5)
    np.testing.assert_array_equal(outs["threads"], outs["inline"])
    np.testing.assert_allclose(outs["rollout3"], outs["rollout"], atol=1e-5)  # jobs on 3 threads
    # a batch mixing topologies is grouped into one rollout call per topology
    from coopt_mujoco.rollout_shard import MujocoRolloutShard

    shard = MujocoRolloutShard(nthread=1)
    from coopt_robot.locomotion import LocomotionRunner

    run = LocomotionRunner(shard, [space.to_robot(designs[0]), hopper.to_robot(hopper.default())], task, seed=0)
    run.reset()
    obs, *_ = run.step(np.zeros((2, 8)))
    assert len(shard.jobs) == 2 and np.all(np.isfinite(obs))


@pytest.mark.parametrize("shard_type", ["threads", "rollout"])
def test_mixed_topologies_read_like_single_robot_shards(shard_type) -> None:
    """A shard mixing Hopper, Walker and Ant on 2 threads reports what one loop shard per robot does."""
    from coopt_mujoco.rollout_shard import MujocoRolloutShard
    from coopt_mujoco.shard import MujocoShard
    from coopt_robot.locomotion import LocomotionRunner

    task = named(LocomotionTask(reset_noise=0.0), "locomotion")
    spaces = [HopperSpace(), WalkerSpace(), AntSpace()]
    robots = [s.to_robot(s.sample(1, np.random.default_rng(i))[0]) for i, s in enumerate(spaces)]
    shard = MujocoShard(nthread=2) if shard_type == "threads" else MujocoRolloutShard(nthread=2)
    mixed = LocomotionRunner(shard, robots, task, seed=0)
    singles = [LocomotionRunner(MujocoShard(), [r], task, seed=0) for r in robots]
    obs = mixed.reset()
    for i, s in enumerate(singles):
        o = s.reset()
        np.testing.assert_array_equal(obs[i, : o.shape[1]], o[0])
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.uniform(-1, 1, (3, 8))
        obs, rew, *_ = mixed.step(a)
        for i, s in enumerate(singles):
            n = robots[i].num_actuators
            o, r, *_ = s.step(a[i : i + 1, :n])
            np.testing.assert_allclose(obs[i, : o.shape[1]], o[0], atol=1e-5)  # rollout: no warm starts
            assert np.all(obs[i, o.shape[1] :] == 0.0)
            assert rew[i] == pytest.approx(r[0], abs=1e-4)
    mixed.shard.close()


def test_rollout_jobs_never_share_scratch_data_across_topologies() -> None:
    """Two grammar hexapods with equal state sizes but different trees (sparse inertia sizes) step right."""
    grammar = pytest.importorskip("coopt_grammar.space")
    from coopt_mujoco.rollout_shard import MujocoRolloutShard, size_signature
    from coopt_mujoco.shard import MujocoShard
    from coopt_robot.locomotion import LocomotionRunner

    space = grammar.HexapodGrammarSpace()
    designs = space.sample(7, np.random.default_rng(0))
    robots = [space.robot(designs[1]), space.robot(designs[6])]
    a, b = (compile_robot(r).model for r in robots)
    assert size_signature(a) == size_signature(b) and a.nM != b.nM  # what rollout itself checks is equal
    task = named(LocomotionTask(reset_noise=0.0), "locomotion")
    runs = [LocomotionRunner(MujocoRolloutShard(nthread=1), robots, task, seed=0),
            LocomotionRunner(MujocoShard(), robots, task, seed=0)]
    obs = [r.reset() for r in runs]
    rng = np.random.default_rng(0)
    for _ in range(10):
        act = rng.uniform(-1, 1, (2, runs[0].jmask.shape[1]))
        steps = [r.step(act) for r in runs]
        assert not steps[0][4].any()
        np.testing.assert_allclose(steps[0][0], steps[1][0], atol=1e-4)
    assert len(runs[0].shard.jobs) == 2 and obs[0].shape == obs[1].shape


@pytest.mark.parametrize("nthread", [1, 2])
def test_rollout_shard_flags_instability(nthread) -> None:
    """One rollout job of both robots (1 thread), or each robot alone in its job, stepped in place (2)."""
    from coopt_mujoco.rollout_shard import MujocoRolloutShard, _Single
    from coopt_robot.locomotion import LocomotionRunner

    space = named(HopperSpace(), "hopper")
    shard = MujocoRolloutShard(nthread=nthread)
    run = LocomotionRunner(shard, [space.to_robot(space.default())] * 2, named(LocomotionTask(), "locomotion"), seed=0)
    run.reset()
    nq = shard.compiled[0].model.nq
    if nthread == 1:
        assert len(shard.jobs) == 1
        shard.layout.state_view(0)[1 + nq :] = 1e30  # diverged velocities of robot 0
    else:
        assert all(isinstance(j, _Single) for j in shard.jobs)
        shard.compiled[0].data.qvel[:] = 1e30
    obs, reward, term, trunc, unstable = run.step(np.zeros((2, 3)))
    assert unstable.tolist() == [True, False] and term[0] and np.all(np.isfinite(obs))
    run.reset(np.array([0]))
    *_, unstable = run.step(np.zeros((2, 3)))
    assert not unstable.any()
    shard.close()


def test_thread_shard_flags_instability() -> None:
    from coopt_mujoco.shard import MujocoShard
    from coopt_robot.locomotion import LocomotionRunner

    space = named(HopperSpace(), "hopper")
    shard = MujocoShard(nthread=2)
    run = LocomotionRunner(shard, [space.to_robot(space.default())] * 3, named(LocomotionTask(), "locomotion"), seed=0)
    run.reset()
    shard.compiled[1].data.qvel[:] = 1e30  # diverged velocities of robot 1
    obs, reward, term, trunc, unstable = run.step(np.zeros((3, 3)))
    assert unstable.tolist() == [False, True, False] and term[1] and np.all(np.isfinite(obs))
    run.reset(np.array([1]))
    *_, unstable = run.step(np.zeros((3, 3)))
    assert not unstable.any()
    shard.close()


def test_mp4_video_of_a_design(tmp_path) -> None:
    import imageio_ffmpeg
    from coopt_robot.video import record

    space = named(WalkerSpace(), "walker")
    env = named(MujocoSimulator(width=64, height=48), "mujoco").make_env(
        space, space.default(), named(LocomotionTask(), "locomotion"))
    path = record(env, tmp_path / "walker.mp4", steps=6, every=2)
    env.close()
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = [f for f in reader]
    assert meta["size"] == (64, 48) and len(frames) == 4


@pytest.mark.parametrize("root_joint", ["free", "planar", "fixed"])
def test_every_root_joint_runs_on_every_engine(root_joint) -> None:
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "robot" / "tests"))
    from coopt_mujoco.rollout_shard import MujocoRolloutShard
    from coopt_mujoco.shard import MujocoShard
    from coopt_pybullet.shard import PybulletShard
    from coopt_robot.locomotion import LocomotionRunner
    from test_description import make_robot

    robot = make_robot(root_joint)
    task = named(LocomotionTask(min_height=-10.0), "locomotion")
    first = []
    for shard in (MujocoShard(), MujocoRolloutShard(nthread=1), MujocoShard(nthread=2), PybulletShard()):
        run = LocomotionRunner(shard, [robot], task, seed=0)
        obs0 = run.reset()
        for _ in range(5):
            obs, reward, term, trunc, unstable = run.step(np.full((1, 2), 0.3))
            assert np.all(np.isfinite(obs)) and not unstable[0]
        first.append(obs0)
        shard.close()
    np.testing.assert_allclose(first[0], first[1])
    np.testing.assert_allclose(first[0], first[2])
    np.testing.assert_allclose(first[0], first[3], atol=1e-5)


def test_export_writes_mjcf_and_urdf_that_load_and_a_still(tmp_path):
    import matplotlib.image
    import pybullet as pb

    space = HopperSpace()
    space.name = "hopper"
    files = MujocoSimulator().export(space, space.default(), tmp_path / "best")
    assert [f.name for f in files] == ["robot.xml", "robot.urdf", "robot.png"]
    still = matplotlib.image.imread(str(files[2]))
    assert still.shape[:2] == (360, 480) and still[..., :3].std() > 0.01  # a picture, not a blank frame
    model = mujoco.MjModel.from_xml_path(str(files[0]))
    assert model.nu == 3  # the Hopper's three actuated joints
    client = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(files[1]), physicsClientId=client)
        assert pb.getNumJoints(body, physicsClientId=client) >= 3
    finally:
        pb.disconnect(client)
