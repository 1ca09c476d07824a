"""coopt plugin entry point: the ``mjwarp`` simulator."""

from __future__ import annotations

from coopt_core.hookspecs import Register, hookimpl


@hookimpl
def register_simulators(register: Register) -> None:
    from coopt_mjwarp.simulator import MjwarpSimulator

    register(MjwarpSimulator, name="mjwarp",
             description="MuJoCo Warp: designs of one topology in one batched model (per-world masses, sizes, "
                         "joints), stepped on the CPU or a CUDA GPU; task math on the device.")


@hookimpl
def register_config_dirs() -> list[str]:
    return ["pkg://coopt_mjwarp.conf"]
