"""The locomotion task of the N-LIMB experiments (thesis table 4.1, shared/specs/hexapod_grammar.md)."""

from __future__ import annotations

from typing import Any

from coopt_robot.locomotion import LocomotionTask

HEIGHT_SCAN_TERRAINS = ("gaps", "walls")
"""Terrains on which the N-LIMB task observes terrain heights unless told otherwise."""


class NlimbLocomotionTask(LocomotionTask):
    """:class:`coopt_robot.locomotion.LocomotionTask` with the reward and episode settings of N-LIMB.

    Per step: forward progress x 3.8, alive bonus 0.5, termination cost 2.0, energy cost scale 0.01,
    squared-action cost 0.035, joints-at-limit cost 0.2; control step 1/60 s (4 physics steps of
    1/240 s); at most 1000 steps; terminated when the torso falls below 0.08 m (no pitch limit).

    Args:
        terrain: ``"flat_field"`` (Flat), ``"gaps"`` (Gaps) or ``"walls"`` (Walls) height fields, or any
            terrain of :mod:`coopt_robot.terrain`.
        terrain_params: Keyword arguments of the terrain (e.g. ``{"seed": 3}``).
        height_scan: Append the terrain heights at the spec's 14 x 10 grid around the torso to the
            observation (N-LIMB's policy fuses them after self-attention). None: on for the Gaps and
            Walls height fields, off on flat terrains, where they carry no information.
        resample_terrain: New gaps or walls for every batch (at least once per episode length), as
            the thesis resamples obstacles during training; evaluation batches draw theirs from
            the evaluation seed.
        **overrides: Any other :class:`LocomotionTask` argument.
    """

    def __init__(
        self,
        terrain: str = "flat_field",
        terrain_params: dict[str, Any] | None = None,
        max_steps: int = 1000,
        timestep: float = 1.0 / 240.0,
        frame_skip: int = 4,
        alive_bonus: float = 0.5,
        dead_cost: float = 2.0,
        progress_weight: float = 3.8,
        electricity_cost: float = 0.01,
        stall_torque_cost: float = 0.035,
        joints_at_limit_cost: float = 0.2,
        target_distance: float = 1000.0,
        min_height: float | None = 0.08,
        max_abs_pitch: float | None = -1.0,
        reset_noise: float = 0.1,
        append_design: bool = False,
        instability_speed: float = 1000.0,
        height_scan: bool | None = None,
        resample_terrain: bool = True,
    ) -> None:
        if height_scan is None:
            height_scan = terrain in HEIGHT_SCAN_TERRAINS
        super().__init__(
            terrain=terrain, terrain_params=terrain_params, max_steps=max_steps, timestep=timestep,
            frame_skip=frame_skip, alive_bonus=alive_bonus, dead_cost=dead_cost, progress_weight=progress_weight,
            electricity_cost=electricity_cost, stall_torque_cost=stall_torque_cost,
            joints_at_limit_cost=joints_at_limit_cost, target_distance=target_distance, min_height=min_height,
            max_abs_pitch=max_abs_pitch, reset_noise=reset_noise, append_design=append_design,
            instability_speed=instability_speed, height_scan=bool(height_scan),
            resample_terrain=resample_terrain,
        )
