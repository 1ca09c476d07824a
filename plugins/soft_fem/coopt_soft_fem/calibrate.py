"""Real-to-sim pressure calibration: an affine fit of simulated vs real bending (thesis fig. 5.9).

Measure a real PneuNet's bending angle at several pressures; for each, find the simulated pressure
at which our leg (root clamped, no floor, gravity on) bends as much; fit ``sim = a + b * real``.
The result is the simulator's ``pressure_map``. Command line::

    python -m coopt_soft_fem.calibrate --real 10 20 30 ... --angle 5 11 ...   (degrees)
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from coopt_core.errors import ConfigError
from coopt_soft_fem.fem.contact import ContactParams
from coopt_soft_fem.fem.mesh import LegGeometry, pneunet_leg
from coopt_soft_fem.fem.model import FullModel
from coopt_soft_fem.fem.scene import Part, Scene, SimParams


class BendingRig:
    """A single leg clamped at its root face, hanging in the air, for bending tests.

    Static bends are measured by a quasi-static ramp: the pressure rises level by level and the
    leg settles (heavily mass-damped dynamics) before each angle is read.

    Args:
        geom: Leg geometry.
        p_hi: Highest simulated pressure of the curve (kPa).
        levels: Number of pressure levels.
        settle: Seconds of settling per level.
    """

    def __init__(self, geom: LegGeometry | None = None, p_hi: float = 500.0, levels: int = 20,
                 settle: float = 0.4) -> None:
        leg = pneunet_leg(geom or LegGeometry()).transformed(np.eye(3), (0.0, 0.0, 200.0))
        self.leg = leg
        prm = SimParams(contact=ContactParams(floor_z=-1e9), rayleigh_mass=20.0)
        self.model = FullModel(Scene([Part(leg, regulator=0, fixed=leg.node_sets["root"])], params=prm))
        self.tip = leg.node_sets["tip"]
        self.root = leg.node_sets["root"]
        self.p_hi, self.levels, self.settle = float(p_hi), int(levels), float(settle)
        self._curve: tuple[np.ndarray, np.ndarray] | None = None

    def _angle_now(self) -> float:
        x, x0 = self.model.x, self.leg.nodes
        d = x[self.tip].mean(axis=0) - x[self.root].mean(axis=0)
        d0 = x0[self.tip].mean(axis=0) - x0[self.root].mean(axis=0)
        return float(np.degrees(np.arctan2(-d[2], np.hypot(d[0], d[1]))
                                - np.arctan2(-d0[2], np.hypot(d0[0], d0[1]))))

    def curve(self) -> tuple[np.ndarray, np.ndarray]:
        """``(pressures, angles)``: the quasi-static bending curve (degrees, downward positive)."""
        if self._curve is None:
            m = self.model
            m.reset()
            pressures = np.linspace(0.0, self.p_hi, self.levels + 1)
            angles = []
            steps = max(1, int(round(self.settle / m.scene.params.dt)))
            prev = 0.0
            for p in pressures:
                for k in range(steps):
                    frac = min(1.0, (k + 1) / (steps / 2))
                    if not m.step(np.array([prev + frac * (p - prev)])):
                        raise ConfigError(f"The bending rig became unstable at {p:g} kPa: {m.reason}.")
                prev = p
                angles.append(self._angle_now())
            self._curve = (pressures, np.asarray(angles))
        return self._curve

    def angle(self, sim_pressure: float) -> float:
        """Bending angle at a simulated pressure (interpolated on :meth:`curve`)."""
        p, a = self.curve()
        return float(np.interp(sim_pressure, p, a))

    def pressure_for(self, angle: float) -> float:
        """The simulated pressure giving bending ``angle``."""
        p, a = self.curve()
        if not a.min() <= angle <= a.max() or np.any(np.diff(a) <= 0):
            raise ConfigError(
                f"A bend of {angle:.1f} deg is outside the simulated leg's monotonic range up to {self.p_hi:g} kPa "
                f"({a.min():.1f} to {a.max():.1f} deg); raise p_hi or check the measurement."
            )
        return float(np.interp(angle, a, p))


def fit_pressure_map(real: Sequence[float], angles: Sequence[float], rig: BendingRig | None = None) -> dict:
    """Fit the affine map from measured (real pressure, bending angle) pairs.

    Returns:
        ``{"real": [r0, r1], "sim": [s0, s1], "points": [[real, sim], ...]}``, usable as ``sim.pressure_map``.
    """
    real = np.asarray(real, dtype=float)
    angles = np.asarray(angles, dtype=float)
    if real.size < 2 or real.size != angles.size:
        raise ConfigError(
            f"Calibration needs >= 2 (pressure, angle) pairs of equal count; got {real.size}, {angles.size}."
        )
    rig = rig or BendingRig()
    sim = np.array([rig.pressure_for(a) for a in angles])
    slope, offset = np.polyfit(real, sim, 1)
    r0, r1 = float(real.min()), float(real.max())
    return {"real": [r0, r1], "sim": [offset + slope * r0, offset + slope * r1],
            "points": np.c_[real, sim].tolist()}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--real", type=float, nargs="+", required=True, help="real pressures (kPa)")
    ap.add_argument("--angle", type=float, nargs="+", required=True, help="measured bending angles (deg)")
    args = ap.parse_args(argv)
    out = fit_pressure_map(args.real, args.angle)
    print(f"pressure_map: {{real: {out['real']}, sim: {[round(s, 2) for s in out['sim']]}}}")


if __name__ == "__main__":
    main()
