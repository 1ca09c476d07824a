"""Snapshot animations: full-order runs of designs whose legs cycle through their pressure extremes."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from coopt_soft_fem.fem.mesh import DEFAULT_LEG, LegGeometry
from coopt_soft_fem.fem.model import FullModel
from coopt_soft_fem.fem.robot import crawler_scene
from coopt_soft_fem.fem.scene import SimParams

Schedule = Callable[[float], np.ndarray]


def gray_code(n: int) -> list[np.ndarray]:
    """The 2^n vertices of the n-cube in Gray-code order (a Hamiltonian path: one bit flips per move)."""
    return [np.array([(i ^ (i >> 1)) >> b & 1 for b in range(n)], dtype=float) for i in range(2**n)]


def hypercube_schedule(n: int, hold: float, p_max: float, rate: float) -> tuple[Schedule, float]:
    """Target pressures walking the on/off hypercube of ``n`` independent chambers.

    Returns:
        ``(targets(t), duration)``; rate limiting is applied by :func:`animate`.
    """
    verts = gray_code(n)
    duration = hold * len(verts)

    def targets(t: float) -> np.ndarray:
        return verts[min(int(t / hold), len(verts) - 1)] * p_max

    return targets, duration


def animate(design: Sequence[int], n_regulators: int, targets: Schedule, duration: float,
            geom: LegGeometry = DEFAULT_LEG, params: SimParams | None = None, rate: float = np.inf,
            every: int = 2, model_cls=FullModel, **scene_kw) -> dict:
    """Simulate a design under rate-limited target pressures and record its parts.

    Args:
        design: Slot entries (0 empty, else a regulator index + 1; up to ``n_regulators``).
        n_regulators: Number of pressure inputs.
        targets: Target pressures (simulator units) as a function of time.
        duration: Seconds to simulate.
        geom: Leg geometry.
        params: Simulation parameters.
        rate: Pressure rate limit (simulator kPa/s).
        every: Record every this many steps.
        model_cls: :class:`FullModel` or :class:`~coopt_soft_fem.fem.reduced.ReducedModel`.
        **scene_kw: Passed to :func:`crawler_scene` (reductions).

    Returns:
        ``{"positions": (T, N, 3) world positions, "leg": (S, n, 3) leg snapshots in the leg frame,
        "disk": (T, n, 3), "centre": (T, 3), "unstable": bool, "model": the model}``.
    """
    scene = crawler_scene(design, geom, params, **scene_kw)
    scene.n_regulators = n_regulators
    model = model_cls(scene)
    h = scene.params.dt
    steps = int(round(duration / h))
    p = np.zeros(n_regulators)
    pos, legs, disks, centre = [], [], [], []
    for k in range(steps):
        goal = np.asarray(targets(k * h), dtype=float)
        p = p + np.clip(goal - p, -rate * h, rate * h)
        if not model.step(p):
            break
        if (k + 1) % every == 0:
            x = model.positions()
            pos.append(x)
            centre.append(model.centre(0))
            disks.append(model.part_positions(0))
            for i, part in enumerate(scene.parts[1:], start=1):
                legs.append(model.part_positions(i) @ part.rotation)  # back into the slot-0 frame
    return {"positions": np.asarray(pos), "leg": np.asarray(legs), "disk": np.asarray(disks),
            "centre": np.asarray(centre), "unstable": model.unstable, "model": model}
