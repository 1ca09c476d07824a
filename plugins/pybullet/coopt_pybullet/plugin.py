"""coopt plugin entry point: the ``pybullet`` simulator."""

from __future__ import annotations

from coopt_core.hookspecs import Register, hookimpl


@hookimpl
def register_simulators(register: Register) -> None:
    from coopt_pybullet.simulator import PybulletSimulator

    register(PybulletSimulator, name="pybullet",
             description="PyBullet rigid bodies (DIRECT): one client per worker, TinyRenderer frames.")


@hookimpl
def register_config_dirs() -> list[str]:
    return ["pkg://coopt_pybullet.conf"]
