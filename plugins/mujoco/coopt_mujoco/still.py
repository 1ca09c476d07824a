"""A still picture of a robot standing in its spawn pose, from MuJoCo's offscreen renderer."""

from __future__ import annotations

from pathlib import Path

import mujoco


def save_still(mjcf: str, path: str | Path, width: int = 480, height: int = 360) -> Path:
    """Render the MJCF model after ``mj_forward`` to a PNG at ``path``, looking at the first body.

    Raises:
        Exception: Whatever MuJoCo raises without an OpenGL context (set ``MUJOCO_GL=osmesa`` or ``egl``).
    """
    import matplotlib.image

    model = mujoco.MjModel.from_xml_string(mjcf)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = data.subtree_com[1]
    cam.distance, cam.azimuth, cam.elevation = 2.2, 135.0, -20.0
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera=cam)
        matplotlib.image.imsave(str(path), renderer.render())
    return Path(path)
