"""Assemble a crawler scene from a design: the disk plus a leg in each occupied slot."""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from coopt_soft_fem.fem.mesh import DEFAULT_LEG, LegGeometry, TetMesh, disk, pneunet_leg
from coopt_soft_fem.fem.scene import Part, Scene, SimParams, rot_z

N_SLOTS = 8
N_REGULATORS = 3


@lru_cache(maxsize=8)
def crawler_meshes(geom: LegGeometry = DEFAULT_LEG) -> tuple[TetMesh, TetMesh]:
    """The (leg, disk) meshes for a leg geometry (cached; treat as read-only)."""
    return pneunet_leg(geom), disk(geom, N_SLOTS)


def slot_rotation(slot: int) -> np.ndarray:
    """Rotation taking the slot-0 leg into slot ``slot`` (45 degrees per slot about the disk axis)."""
    return rot_z(2 * np.pi * slot / N_SLOTS)


def crawler_scene(
    design: Sequence[int],
    geom: LegGeometry = DEFAULT_LEG,
    params: SimParams | None = None,
    leg_reduction=None,
    disk_reduction=None,
) -> Scene:
    """The scene of a crawler design.

    Args:
        design: 8 entries, 0 for an empty slot or the regulator (1-3) driving that slot's leg.
        geom: Leg geometry.
        params: Simulation parameters.
        leg_reduction: A leg reduction, rotated into each slot (reduced models).
        disk_reduction: A disk reduction (reduced models).

    Returns:
        Part 0 is the disk; then one part per leg in slot order.
    """
    leg, dsk = crawler_meshes(geom)
    parts = [Part(dsk, reduction=disk_reduction)]
    ties = []
    for slot, reg in enumerate(design):
        if int(reg) == 0:
            continue
        parts.append(Part(leg, rotation=slot_rotation(slot), regulator=int(reg) - 1, reduction=leg_reduction))
        k = len(parts) - 1
        for a, b in zip(leg.node_sets["attach"], dsk.node_sets[f"slot{slot}"]):
            ties.append((k, int(a), 0, int(b)))
    return Scene(parts, ties, N_REGULATORS, params or SimParams())
