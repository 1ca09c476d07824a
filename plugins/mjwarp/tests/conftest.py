"""Headless rendering for every test session that imports mujoco (it picks its GL backend at import)."""

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def robot_cases():
    """``{name: (robot, task)}``: the default Hopper and Ant on the level locomotion task, the default
    hexapod grammar design on N-LIMB's task on a plane (``hexapod``) and on its flat height field
    (``hexapod_field``)."""
    from coopt_grammar.space import HexapodGrammarSpace
    from coopt_grammar.task import NlimbLocomotionTask
    from coopt_roboschool.spaces import AntSpace, HopperSpace
    from coopt_robot.locomotion import LocomotionTask

    level = LocomotionTask()
    hexapod = HexapodGrammarSpace()
    return {
        "hopper": (HopperSpace().to_robot(HopperSpace().default()), level),
        "ant": (AntSpace().to_robot(AntSpace().default()), level),
        "hexapod": (hexapod.to_robot(hexapod.default()), NlimbLocomotionTask(terrain="level")),
        "hexapod_field": (hexapod.to_robot(hexapod.default()), NlimbLocomotionTask()),
    }
