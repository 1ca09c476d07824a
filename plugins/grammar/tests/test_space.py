"""The design spaces: contracts, compilation to robots, settling on flat ground, MJCF export."""

from __future__ import annotations

import numpy as np
import pytest
from coopt_grammar.space import GrammarDesignSpace, HexapodGrammarSpace, QuadrupedGrammarSpace
from coopt_grammar.testing import CHAIN, TINY

from coopt_core.testing import DesignSpaceContract, PluginContract

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("coopt_robot")


class TestHexapodSpace(DesignSpaceContract):
    def make_space(self):
        return HexapodGrammarSpace()

    def invalid_designs(self):
        return [None, "not a design", ["hexapod"], ["big_body"], {"grammar": "hexapod", "rules": ["quadruped"]}]


class TestTinyGraphSpace(DesignSpaceContract):
    def make_space(self):
        return GrammarDesignSpace(grammar={"name": "tiny", **__import__("yaml").safe_load(TINY)})


class TestRecursiveSpace(DesignSpaceContract):
    def make_space(self):
        import yaml

        return GrammarDesignSpace(grammar=yaml.safe_load(CHAIN), max_nodes=9)

    def invalid_designs(self):
        # 12 segments exceed max_nodes=9
        return [None, ["J:HINGE"], ["grow", "J:HINGE"] * 11 + ["end", "J:HINGE"]]


class TestGrammarPlugin(PluginContract):
    plugin_name = "grammar"


def test_describe_and_count():
    space = HexapodGrammarSpace()
    assert space.count() == space.size() == 5_992_704
    assert "5,992,704 designs" in space.describe()
    assert QuadrupedGrammarSpace().count() == 20_736
    d = space.sample(1, np.random.default_rng(0))[0]
    assert space.design_at(space.index(d)) == d


def _settle(space, design, seconds=5.0):
    model = mujoco.MjModel.from_xml_string(space.mjcf(design))
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    com0, energy0 = float(data.subtree_com[1][2]), float(data.energy.sum())
    peak_speed, peak_gain = 0.0, -np.inf
    for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
        peak_speed = max(peak_speed, float(np.abs(data.qvel).max()))
        peak_gain = max(peak_gain, float(data.energy.sum()) - energy0)
    mujoco.mj_forward(model, data)
    return model, data, com0, peak_speed, peak_gain


@pytest.mark.parametrize("space_cls,n", [(HexapodGrammarSpace, 60), (QuadrupedGrammarSpace, 20)])
def test_random_designs_compile_and_settle(space_cls, n):
    space = space_cls()
    designs = [space.default(), *space.sample(n, np.random.default_rng(7))]
    for d in designs:
        robot = space.robot(d)
        assert robot.num_actuators == robot.num_joints > 0
        model, data, com0, peak_speed, peak_gain = _settle(space, d)
        where = str(d)
        assert model.nu == robot.num_actuators, where
        assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)), where
        for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_CONTACTFULL):
            assert data.warning[w].number == 0, where
        # passive springs start relaxed and damping dissipates: total energy must never grow
        assert peak_gain < 1e-3, f"{where}: energy grew by {peak_gain:.4f} J"
        assert peak_speed < 20.0, f"{where}: joint speed peaked at {peak_speed:.1f}"
        assert data.energy[1] < 2.0, f"{where}: kinetic energy {data.energy[1]:.2f} J after 5 s"
        assert 0.0 < data.subtree_com[1][2] <= com0 + 1e-3, where
        depth = min([c.dist for c in data.contact[: data.ncon]] or [0.0])
        assert depth > -0.01, f"{where}: penetration {depth:.4f} m"


def test_mirrored_limbs_compile_to_mirror_images():
    space = HexapodGrammarSpace()
    rng = np.random.default_rng(11)
    for d in space.sample(10, rng):
        graph = space.graph(d)
        model = mujoco.MjModel.from_xml_string(space.mjcf(d))
        data = mujoco.MjData(model)
        # the same random angle on each joint and its mirror twin must give mirror-image poses
        qpos = model.qpos0.copy()
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
        angle = {}
        for j, name in enumerate(names[1:], start=1):
            node_id = int(name.split("_")[0][1:])
            twin = graph.nodes[node_id].twin
            key = (min(node_id, twin) if twin is not None else node_id, name.split("_", 1)[1])
            angle.setdefault(key, rng.uniform(*model.jnt_range[j]) * 0.8)
            qpos[model.jnt_qposadr[j]] = angle[key]
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        checked = 0
        for node in graph.nodes:
            if node.twin is None or node.id > node.twin:
                continue
            lca = _common_ancestor(graph, node.id, node.twin)
            frame = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, _body_name(graph, lca))
            a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, _body_name(graph, node.id))
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, _body_name(graph, node.twin))
            rot = data.xmat[frame].reshape(3, 3)
            pa = rot.T @ (data.xpos[a] - data.xpos[frame])
            pb = rot.T @ (data.xpos[b] - data.xpos[frame])
            # mirror images across the x-z plane of the body both limbs hang from
            assert np.allclose(pa * [1, -1, 1], pb, atol=1e-9), (str(d), node)
            assert abs(pa[1]) > 0.1
            assert model.body_mass[a] == pytest.approx(model.body_mass[b])
            checked += 1
        assert checked >= 4


def _body_name(graph, node_id):
    return f"n{node_id}_{graph.nodes[node_id].symbol.lower()}"


def _common_ancestor(graph, a, b):
    up = set()
    while a is not None:
        up.add(a)
        a = graph.nodes[a].parent
    while b not in up:
        b = graph.nodes[b].parent
    return b


def test_mjcf_export_matches_description_mass():
    space = HexapodGrammarSpace()
    for d in [space.default(), *space.sample(5, np.random.default_rng(5))]:
        robot = space.robot(d)
        model = mujoco.MjModel.from_xml_string(space.mjcf(d))
        assert float(model.body_mass.sum()) == pytest.approx(robot.total_mass(), rel=1e-9)
        assert "<mujoco" in space.mjcf(d)


def test_third_party_plugin_adds_a_grammar(tmp_path):
    """A plugin outside this package ships a grammar file and registers a space for it."""
    import types

    from coopt_grammar.space import ArticulatedGrammarSpace

    from coopt_core.hookspecs import hookimpl
    from coopt_core.registry import Registry

    grammar = tmp_path / "biped.yaml"
    grammar.write_text("""
name: biped
symbols:
  nonterminal_nodes: [START, LEG]
  nonterminal_edges: [HIP]
  terminal_nodes:
    TORSO: {capsules: [[-0.3, 0, 0, 0, 0, 0, 0.05]], sockets: {hip: [-0.15, -0.12, 0]}}
    SHANK: {capsules: [[-0.3, 0, 0, 0, 0, 0, 0.04]], sockets: {end: [-0.3, 0, 0]}}
  terminal_edges:
    HINGE_Y: {socket: hip, rotate: [[z, 90], [y, -90]], hinges: [[z, -60, 60]], actuator: {gear: 40, damping: 1}}
    BALL: {socket: hip, rotate: [[z, 90], [y, -90]], hinges: [[x, -30, 30], [y, -30, 30], [z, -60, 60]],
           actuator: {gear: 20, damping: 1}}
start: START
rules:
  - {name: body, lhs: START, nodes: {t: TORSO, l: LEG}, edges: [[t, HIP, l, mirror]]}
  - {name: leg, lhs: LEG, nodes: {s: SHANK}}
  - {lhs: HIP, choices: [HINGE_Y, BALL]}
""")

    def factory(max_nodes: int | None = None) -> ArticulatedGrammarSpace:
        return ArticulatedGrammarSpace(str(grammar), max_nodes=max_nodes)

    factory.kind = "articulated"
    plugin = types.SimpleNamespace(register_design_spaces=hookimpl(
        lambda register: register(factory, name="biped_grammar", description="Two mirrored legs.")))
    reg = Registry(plugins=[plugin], load_entry_points=False)
    space = reg.create("space", "biped_grammar", {})
    assert space.count() == 2 and "2 designs" in space.describe()
    for d in space.enumerate():
        model, data, *_ = _settle(space, d, seconds=1.0)
        assert model.nu in (2, 6) and np.all(np.isfinite(data.qpos))


def test_padding_bounds_cover_every_design():
    for space, known in ((HexapodGrammarSpace(), 30), (QuadrupedGrammarSpace(), 19)):
        # ball body joints (3) on every body joint + ball shoulders (3) and a limb joint (1) on every leg
        assert space.max_actuators() == known
        obs_bound, act_bound = space.padded_sizes()
        for d in space.sample(40, np.random.default_rng(3)):
            robot = space.robot(d)
            assert robot.num_actuators <= act_bound
            assert 8 + 2 * robot.num_actuators + len(robot.feet) <= obs_bound
        assert space.decode_features(space.features(d)) == d


def test_nlimb_task_has_table_4_1_settings():
    pytest.importorskip("coopt_robot.locomotion")
    from coopt_grammar.task import NlimbLocomotionTask

    task = NlimbLocomotionTask()
    p = task.params
    assert (p["progress_weight"], p["alive_bonus"], p["dead_cost"]) == (3.8, 0.5, 2.0)
    assert (p["electricity_cost"], p["stall_torque_cost"], p["joints_at_limit_cost"]) == (0.01, 0.035, 0.2)
    assert task.dt == pytest.approx(1 / 60) and p["max_steps"] == 1000 and p["min_height"] == 0.08
    for terrain in ("gaps", "walls"):
        assert NlimbLocomotionTask(terrain=terrain).terrain_obj.kind == "heightfield"
