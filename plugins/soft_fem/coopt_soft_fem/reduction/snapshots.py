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


# The layouts of the four test animations (bench/soft_fem/bench_reduction.py): snapshot gaits avoid them,
# so that the accuracy measured on the animations is not measured on training data.
TEST_ANIMATION_DESIGNS: dict[str, tuple[int, ...]] = {
    "hamiltonian": (1, 2, 0, 0, 3, 4, 0, 0),
    "baseline_gait": (1, 1, 0, 0, 2, 2, 0, 0),
    "two_legs_90deg": (1, 0, 2, 0, 0, 0, 0, 0),
    "six_legs_two_groups": (1, 2, 1, 0, 2, 1, 2, 0),
}


def layout_class(design: Sequence[int]) -> tuple[int, ...]:
    """The occupied slots of an 8-slot design up to rotations and reflections of the disk."""
    occ = [int(r > 0) for r in design]
    views = []
    for k in range(len(occ)):
        rot = occ[k:] + occ[:k]
        views += [tuple(rot), tuple(rot[::-1])]
    return min(views)


def random_gait_runs(count: int, p_on: float, seed: int = 7,
                     avoid: Sequence[Sequence[int]] = tuple(TEST_ANIMATION_DESIGNS.values())
                     ) -> list[tuple[tuple[int, ...], int, Schedule]]:
    """Random crawling animations for snapshots: ``count`` designs of 3-6 legs, one per leg layout
    (up to rotations and reflections) and none with the layout of a design in ``avoid``, each leg on
    its own regulator, driven by a sine (60%) or a square wave (40%) of random period (1.5-5 s) and
    phase between 0 and ``p_on`` (simulator kPa).

    Returns:
        ``[(design, regulators, targets(t)), ...]`` for :func:`animate`.
    """
    rng = np.random.default_rng(seed)
    banned = {layout_class(d) for d in avoid}
    runs: list[tuple[tuple[int, ...], int, Schedule]] = []
    while len(runs) < count:
        n = int(rng.integers(3, 7))
        slots = np.sort(rng.choice(8, n, replace=False))
        design = [0] * 8
        for i, s in enumerate(slots):
            design[s] = i + 1
        if layout_class(design) in banned:
            continue
        banned.add(layout_class(design))
        period, phase = rng.uniform(1.5, 5.0, n), rng.uniform(0, 2 * np.pi, n)
        square = rng.random(n) < 0.4

        def targets(t: float, period=period, phase=phase, square=square) -> np.ndarray:
            s = np.sin(2 * np.pi * t / period + phase)
            return p_on * np.where(square, s > 0, 0.5 + 0.5 * s)

        runs.append((tuple(design), n, targets))
    return runs
