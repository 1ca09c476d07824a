"""The refined leg mesh (``LegGeometry.refine``): full-order cost per step, and a clamped-leg ramp.

Usage:
    python bench/soft_fem/refined_mesh.py --stage cost [--steps 40]
    python bench/soft_fem/refined_mesh.py --stage ramp
    python bench/soft_fem/refined_mesh.py --stage rig

``cost``: CPU seconds per full-order step on the default and the refine=2 mesh, for the six-leg and
the two-leg test animations (their first ``steps`` steps). ``ramp``: a leg clamped at its root, gravity
on, its pressure ramped at the rate limit to the top of the default pressure map (343.5 sim kPa) and
held: tip deflection along the way, and whether (and when) a step is flagged. ``rig``: the
calibration's quasi-static bending rig (:class:`~coopt_soft_fem.calibrate.BendingRig`, 12 levels up to
343.5 sim kPa) on both meshes: the bending curve, or where the refined leg fails. Prints its numbers
(docs/soft_fem_results.md, session 11).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_reduction as br  # noqa: E402
from coopt_soft_fem.fem.mesh import LegGeometry, pneunet_leg  # noqa: E402
from coopt_soft_fem.fem.model import FullModel  # noqa: E402
from coopt_soft_fem.fem.robot import crawler_scene  # noqa: E402
from coopt_soft_fem.fem.scene import Part, Scene, SimParams  # noqa: E402


def cost(steps: int) -> None:
    for refine in (1, 2):
        for name in ("six_legs_two_groups", "two_legs_90deg"):
            design, nreg, targets = br.animations(6.0)[name]
            scene = crawler_scene(design, LegGeometry(refine=refine), SimParams())
            scene.n_regulators = nreg
            nodes = sum(part.mesh.num_nodes for part in scene.parts)
            cpu = br._step_cpu(FullModel(scene), nreg, targets, steps * scene.params.dt)
            print(f"refine {refine}, {name}: {nodes} nodes, {cpu / steps * 1e3:.0f} ms CPU per full-order step",
                  flush=True)


def ramp(seconds: float = 1.5, p_top: float = 343.5) -> None:
    h = SimParams().dt
    for refine in (1, 2):
        leg = pneunet_leg(LegGeometry(refine=refine))
        lifted = leg.transformed(np.eye(3), (0.0, 0.0, 50.0))
        model = FullModel(Scene([Part(lifted, regulator=0, fixed=leg.node_sets["root"])], params=SimParams()))
        tip, p, c0 = leg.node_sets["tip"], 0.0, time.process_time()
        for k in range(int(round(seconds / h))):
            p = min(p_top, p + br.RATE * h)
            if not model.step(np.array([p])):
                print(f"refine {refine}: flagged at t = {model.time:.2f} s, p = {p:.1f}: {model.reason}")
                break
            if k % 15 == 0:
                dz = model.x[tip, 2].mean() - lifted.nodes[tip, 2].mean()
                print(f"refine {refine}: t = {k * h:.2f} s, p = {p:6.1f} sim kPa, tip dz = {dz:7.2f} mm", flush=True)
        print(f"refine {refine}: {time.process_time() - c0:.1f} s CPU")


def rig() -> None:
    from coopt_soft_fem.calibrate import BendingRig

    from coopt_core.errors import ConfigError

    for refine in (1, 2):
        try:
            _, angles = BendingRig(LegGeometry(refine=refine), p_hi=343.5, levels=12, settle=0.4).curve()
            print(f"refine {refine}: bend {np.round(angles, 1)} deg at 0-343.5 sim kPa", flush=True)
        except ConfigError as err:
            print(f"refine {refine}: {err}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stage", choices=("cost", "ramp", "rig"), required=True)
    ap.add_argument("--steps", type=int, default=40)
    args = ap.parse_args()
    {"cost": lambda: cost(args.steps), "ramp": ramp, "rig": rig}[args.stage]()


if __name__ == "__main__":
    main()
