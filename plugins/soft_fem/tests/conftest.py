import os
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).parent))  # soft_toys

TINY_LEG = {"n_chambers": 1, "chamber_length": 10.0}


@pytest.fixture(scope="session")
def tiny_cache(tmp_path_factory):
    """A cache holding a cheap reduction of a 1-chamber leg (seconds to build; never the real one)."""
    from coopt_soft_fem.fem.mesh import LegGeometry
    from coopt_soft_fem.reduction import build as B
    from coopt_soft_fem.reduction.snapshots import animate, hypercube_schedule

    path = tmp_path_factory.mktemp("soft_fem_cache")
    old = os.environ.get("COOPT_SOFT_FEM_CACHE")
    os.environ["COOPT_SOFT_FEM_CACHE"] = str(path)
    geom = LegGeometry(**TINY_LEG)
    targets, duration = hypercube_schedule(2, 0.15, 343.5, 600.0)
    out = animate((1, 0, 0, 0, 2, 0, 0, 0), 2, targets, duration, geom, rate=600.0, every=1)
    B.build_reductions(geom, 0.0032, 0.001, 343.5, snapshots={"leg": out["leg"], "disk": out["disk"]},
                       log=lambda *a: None)
    yield path
    if old is None:
        os.environ.pop("COOPT_SOFT_FEM_CACHE", None)
    else:
        os.environ["COOPT_SOFT_FEM_CACHE"] = old


@pytest.fixture
def rng():
    return np.random.default_rng(0)
