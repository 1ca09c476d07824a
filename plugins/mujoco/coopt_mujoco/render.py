"""Frames of compiled robots through MuJoCo's renderer, with a camera that follows the robot."""

from __future__ import annotations

import mujoco
import numpy as np

from coopt_mujoco.compile import CompiledRobot


class RobotRenderers:
    """One MuJoCo renderer per (robot, frame size), kept between frames; the camera looks at the
    torso from the side, far enough back for the robot's whole extent."""

    def __init__(self) -> None:
        self._renderers: dict[tuple[int, int, int], mujoco.Renderer] = {}

    def render(self, index: int, robot: CompiledRobot, width: int, height: int) -> np.ndarray:
        """An RGB frame ``(height, width, 3)`` of ``robot`` (the ``index``-th of its batch) in its current state."""
        key = (index, width, height)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(robot.model, height=height, width=width)
        renderer = self._renderers[key]
        cam = mujoco.MjvCamera()
        cam.lookat[:] = robot.data.xpos[robot.torso]
        cam.distance = 2.5 + 2.0 * float(np.ptp(robot.data.xpos[robot.link_bodies], axis=0).max())
        cam.azimuth = 90.0
        cam.elevation = -15.0
        renderer.update_scene(robot.data, camera=cam)
        return renderer.render().copy()

    def close(self) -> None:
        """Free every renderer (e.g. before the robots are rebuilt)."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
