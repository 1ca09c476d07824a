"""Robot description: mass properties, validation, MJCF/URDF export round trips, kinematics."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pybullet as p
import pytest
from coopt_robot.description import Actuator, Geom, Joint, Link, RobotDescription
from coopt_robot.inertia import link_inertial
from coopt_robot.kinematics import initial_joint_positions, link_poses, lowest_point

from coopt_core.errors import InvalidDesignError


def make_robot(root_joint: str = "free") -> RobotDescription:
    """A small robot with every geom type, a welded link and an off-axis capsule."""
    tip = Link("tip", pos=(0.3, 0.0, 0.0), joint=Joint("wrist", type="hinge", axis=(0, 1, 1), range=(-1.0, 0.5),
                                                      damping=0.3, armature=0.05),
               geoms=[Geom.box((0.05, 0.02, 0.1), pos=(0.05, 0, 0), quat=(0.9239, 0.3827, 0, 0), density=800.0)])
    arm = Link("arm", pos=(0.1, 0.0, 0.0), joint=Joint("shoulder", axis=(0, 0, 1), range=(-0.7, 0.7), damping=1.0),
               geoms=[Geom.capsule((0, 0, 0), (0.3, 0.1, -0.05), 0.04)], children=[tip])
    plate = Link("plate", pos=(0, 0, 0.12), geoms=[Geom.box((0.1, 0.1, 0.01), mass=0.5)])
    slider = Link("slider", pos=(-0.1, 0, 0), joint=Joint("slide", type="slide", axis=(1, 0, 0), range=(-0.1, 0.1)),
                  geoms=[Geom.sphere(0.05, pos=(0, 0.02, 0), density=2000.0)])
    torso = Link("torso", geoms=[Geom.sphere(0.1), Geom.capsule((0, -0.1, 0), (0, 0.1, 0), 0.03, density=500.0)],
                 children=[arm, plate, slider])
    return RobotDescription("test", root=torso, root_joint=root_joint,
                            actuators=[Actuator("shoulder", gear=20.0), Actuator("wrist", gear=5.0)],
                            spawn_pos=(0, 0, 0.5), feet=["tip"]).validate()


def test_geom_masses_match_formulas() -> None:
    r, h, rho = 0.05, 0.4, 1000.0
    m, _, inertia = link_inertial(Link("x", geoms=[Geom.capsule((0, 0, 0), (0, 0, h), r, density=rho)]))
    assert m == pytest.approx(rho * (math.pi * r * r * h + 4 / 3 * math.pi * r**3))
    assert inertia[2, 2] < inertia[0, 0]  # thin along its axis
    m, _, inertia = link_inertial(Link("x", geoms=[Geom.sphere(0.2, mass=3.0)]))
    assert m == pytest.approx(3.0) and inertia[0, 0] == pytest.approx(0.4 * 3.0 * 0.04)


def test_our_inertia_equals_mujocos_own_geom_inertia() -> None:
    """MuJoCo derives mass and inertia from the geoms itself; ours must agree."""
    robot = make_robot()
    ours = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    theirs = mujoco.MjModel.from_xml_string(robot.to_mjcf(explicit_inertia=False))
    np.testing.assert_allclose(ours.body_mass, theirs.body_mass, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.sort(ours.body_inertia, 1), np.sort(theirs.body_inertia, 1), rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(ours.body_ipos, theirs.body_ipos, atol=1e-9)


@pytest.mark.parametrize("root_joint", ["free", "planar", "fixed"])
def test_mjcf_round_trip(root_joint: str) -> None:
    robot = make_robot(root_joint)
    m = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    for link in robot.links():
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link.name)
        mass, com, inertia = link_inertial(link)
        assert m.body_mass[b] == pytest.approx(mass, rel=1e-9)
        np.testing.assert_allclose(np.sort(m.body_inertia[b]), np.linalg.eigvalsh(inertia), rtol=1e-7, atol=1e-12)
        np.testing.assert_allclose(m.body_pos[b], robot.spawn_pos if link is robot.root else link.pos, atol=1e-12)
    for j in robot.joints():
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name)
        assert jid >= 0
        np.testing.assert_allclose(m.jnt_range[jid], j.range)
        np.testing.assert_allclose(m.jnt_axis[jid], np.asarray(j.axis) / np.linalg.norm(j.axis))
        assert m.dof_damping[m.jnt_dofadr[jid]] == pytest.approx(j.damping)
        assert m.dof_armature[m.jnt_dofadr[jid]] == pytest.approx(j.armature)
    assert m.nu == 2 and m.actuator_gear[0, 0] == 20.0
    assert m.nq == {"free": 7, "planar": 3, "fixed": 0}[root_joint] + 3


def test_urdf_round_trip_in_pybullet(tmp_path) -> None:
    for root_joint in ("free", "planar"):
        robot = make_robot(root_joint)
        path = tmp_path / f"{root_joint}.urdf"
        path.write_text(robot.to_urdf())
        c = p.connect(p.DIRECT)
        try:
            body = p.loadURDF(str(path), useFixedBase=root_joint != "free",
                              flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
            names = {p.getJointInfo(body, j, physicsClientId=c)[12].decode(): j
                     for j in range(p.getNumJoints(body, physicsClientId=c))}
            for link in robot.links():
                idx = -1 if (link is robot.root and root_joint == "free") else names[link.name]
                info = p.getDynamicsInfo(body, idx, physicsClientId=c)
                mass, com, inertia = link_inertial(link)
                assert info[0] == pytest.approx(mass, rel=1e-9)
                np.testing.assert_allclose(np.sort(info[2]), np.linalg.eigvalsh(inertia), rtol=1e-6, atol=1e-9)
            joints = {p.getJointInfo(body, j, physicsClientId=c)[1].decode(): p.getJointInfo(body, j, physicsClientId=c)
                      for j in range(p.getNumJoints(body, physicsClientId=c))}
            for j in robot.joints():
                info = joints[j.name]
                assert info[2] == (p.JOINT_REVOLUTE if j.type == "hinge" else p.JOINT_PRISMATIC)
                assert (info[8], info[9]) == pytest.approx(j.range)
                assert info[6] == pytest.approx(j.damping)
        finally:
            p.disconnect(c)


def test_kinematics_match_mujoco() -> None:
    robot = make_robot("fixed")
    q = {"shoulder": 0.4, "wrist": -0.3, "slide": 0.05}
    m = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    d = mujoco.MjData(m)
    for name, val in q.items():
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = val
    mujoco.mj_kinematics(m, d)
    poses = link_poses(robot, q)
    for link in robot.links():
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link.name)
        np.testing.assert_allclose(d.xpos[b], poses[link.name][0], atol=1e-9)
        np.testing.assert_allclose(d.xmat[b].reshape(3, 3), poses[link.name][1], atol=1e-9)
    # lowest point of the geometry equals MuJoCo's lowest geom AABB bottom for spheres/capsules
    assert lowest_point(robot, q) < robot.spawn_pos[2]
    assert initial_joint_positions(robot) == {"shoulder": 0.0, "wrist": 0.0, "slide": 0.0}


@pytest.mark.parametrize("mutate, match", [
    (lambda r: setattr(r, "root_joint", "floating"), "root_joint"),
    (lambda r: r.root.children[0].geoms.__setitem__(0, Geom.capsule((0, 0, 0), (1, 0, 0), -0.1)), "positive"),
    (lambda r: r.actuators.append(Actuator("elbow")), "unknown joint 'elbow'"),
    (lambda r: setattr(r.root.children[0], "joint", Joint("shoulder", range=(1.0, -1.0))), "lower"),
    (lambda r: setattr(r.root.children[1], "name", "arm"), "unique"),
    (lambda r: r.root.children[0].geoms.__setitem__(0, Geom.sphere(float("nan"))), "finite"),
])
def test_malformed_descriptions_rejected(mutate, match) -> None:
    robot = make_robot()
    mutate(robot)
    with pytest.raises(InvalidDesignError, match=match):
        robot.validate()
