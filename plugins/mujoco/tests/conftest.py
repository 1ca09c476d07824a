"""Headless rendering for every test session that imports mujoco (it picks its GL backend at import)."""

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")
