"""coopt-robot: a simulator-neutral articulated robot description and the shared rigid-body machinery.

Importing it picks a headless OpenGL backend for MuJoCo's renderer when none is configured and there
is no display (``MUJOCO_GL=osmesa`` if libOSMesa is installed, else ``egl``); MuJoCo reads the variable
when it is first imported.
"""

import os as _os


def _headless_gl() -> None:
    if "MUJOCO_GL" in _os.environ or _os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY"):
        return
    import ctypes.util

    _os.environ["MUJOCO_GL"] = "osmesa" if ctypes.util.find_library("OSMesa") else "egl"
    _os.environ.setdefault("PYOPENGL_PLATFORM", _os.environ["MUJOCO_GL"])


_headless_gl()
