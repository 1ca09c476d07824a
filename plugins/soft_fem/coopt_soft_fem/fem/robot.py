"""Assemble a crawler scene from a design: the disk plus a leg in each occupied slot."""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from coopt_soft_fem.fem.mesh import DEFAULT_LEG, LegGeometry, TetMesh, disk, pneunet_leg
from coopt_soft_fem.fem.scene import Part, Scene, SimParams, Tie, rot_z

N_SLOTS = 8
N_REGULATORS = 3


@lru_cache(maxsize=8)
def crawler_meshes(geom: LegGeometry = DEFAULT_LEG) -> tuple[TetMesh, TetMesh]:
    """The (leg, disk) meshes for a leg geometry (cached; treat as read-only)."""
    return pneunet_leg(geom), disk(geom, N_SLOTS)


def slot_rotation(slot: int) -> np.ndarray:
    """Rotation taking the slot-0 leg into slot ``slot`` (45 degrees per slot about the disk axis)."""
    return rot_z(2 * np.pi * slot / N_SLOTS)


TIE_MODES = ("nodes", "root")


def crawler_scene(
    design: Sequence[int],
    geom: LegGeometry = DEFAULT_LEG,
    params: SimParams | None = None,
    leg_reduction=None,
    disk_reduction=None,
    tie: str = "nodes",
) -> Scene:
    """The scene of a crawler design.

    Args:
        design: 8 entries, 0 for an empty slot or the regulator (1-3) driving that slot's leg.
        geom: Leg geometry.
        params: Simulation parameters.
        leg_reduction: A leg reduction, rotated into each slot (reduced models).
        disk_reduction: A disk reduction (reduced models).
        tie: How legs hold to the disk: ``"nodes"``, the leg's 4 ``attach`` nodes to the coinciding
            disk nodes; ``"root"``, every node of the leg's ``root_block`` (the root segment inside
            the disk) to the disk point it lies at, which spreads the load over the root instead of
            four points.

    Returns:
        Part 0 is the disk; then one part per leg in slot order.

    Raises:
        ValueError: For an unknown ``tie``.
    """
    if tie not in TIE_MODES:
        raise ValueError(f"tie={tie!r} is not a crawler tie mode; valid: {', '.join(TIE_MODES)}.")
    leg, dsk = crawler_meshes(geom)
    parts = [Part(dsk, reduction=disk_reduction)]
    ties: list = []
    for slot, reg in enumerate(design):
        if int(reg) == 0:
            continue
        rot = slot_rotation(slot)
        parts.append(Part(leg, rotation=rot, regulator=int(reg) - 1, reduction=leg_reduction))
        k = len(parts) - 1
        if tie == "nodes":
            for a, b in zip(leg.node_sets["attach"], dsk.node_sets[f"slot{slot}"]):
                ties.append((k, int(a), 0, int(b)))
        else:
            ties += root_ties(leg, dsk, rot, k)
    return Scene(parts, ties, N_REGULATORS, params or SimParams())


def root_ties(leg: TetMesh, dsk: TetMesh, rotation: np.ndarray, part: int) -> list[Tie]:
    """Ties from every ``root_block`` node of a leg placed by ``rotation`` to the disk point there."""
    block = leg.node_sets["root_block"]
    nodes, weights = dsk.locate(leg.nodes[block] @ np.asarray(rotation).T)
    return [Tie(part, int(a), 0, tuple(int(n) for n in nb), tuple(float(w) for w in wb))
            for a, nb, wb in zip(block, nodes, weights)]
