"""The real-to-sim calibration recovers a known affine map."""

import numpy as np
import pytest
from coopt_soft_fem.calibrate import BendingRig, fit_pressure_map
from coopt_soft_fem.fem.mesh import LegGeometry

from coopt_core.errors import ConfigError


def test_calibration_recovers_known_affine_map():
    rig = BendingRig(LegGeometry(n_chambers=1, chamber_length=10.0), p_hi=300.0, levels=12, settle=0.3)
    p, a = rig.curve()
    assert np.all(np.diff(a) > 0) and a[-1] > a[0] + 2.0  # bends down, more with more pressure
    # "real" bends made by our own leg under a known map sim = 20 + 3 * real
    real = np.array([15.0, 40.0, 70.0])
    angles = [rig.angle(20.0 + 3.0 * r) for r in real]
    out = fit_pressure_map(real, angles, rig)
    np.testing.assert_allclose(out["sim"], [65.0, 230.0], rtol=1e-6)
    with pytest.raises(ConfigError, match="outside"):
        rig.pressure_for(a[-1] + 10.0)
    with pytest.raises(ConfigError, match=">= 2"):
        fit_pressure_map([10.0], [1.0], rig)
