"""The friction solver of a benchmark process, chosen by ``COOPT_BENCH_FRICTION_SOLVER``.

``COOPT_BENCH_FRICTION_SOLVER=newton python bench/soft_fem/refined_mesh.py ...`` runs every model the
benchmark builds (full and reduced order) with ``ContactParams(solver="newton")``
(:func:`coopt_soft_fem.fem.contact.newton_friction`) instead of the default one-shot schedule. Its
full-order reference runs are cached under names ending in :func:`tag` and its results recorded under
keys ending in it, so that they never mix with the default solver's.
"""

from __future__ import annotations

import os

from coopt_soft_fem.fem.contact import FRICTION_SOLVERS, ContactParams

ENV = "COOPT_BENCH_FRICTION_SOLVER"


def solver() -> str:
    """The solver named by :data:`ENV` (default ``schedule``)."""
    name = os.environ.get(ENV, "schedule")
    if name not in FRICTION_SOLVERS:
        raise SystemExit(f"{ENV}={name!r} is not a friction solver; valid options: {', '.join(FRICTION_SOLVERS)}.")
    return name


def tag() -> str:
    """Suffix of cache files and result keys: empty for the default solver, else ``_<solver>``."""
    return "" if solver() == "schedule" else f"_{solver()}"


def apply() -> None:
    """Make :data:`ENV`'s solver the default of every ``ContactParams`` built in this process (the
    benchmarks build their parameters in many places, always from the defaults)."""
    fields = list(ContactParams.__dataclass_fields__)
    defaults = list(ContactParams.__init__.__defaults__)
    # __init__'s defaults are those of the fields, in order; every field has one
    defaults[fields.index("solver") - (len(fields) - len(defaults))] = solver()
    ContactParams.__init__.__defaults__ = tuple(defaults)
