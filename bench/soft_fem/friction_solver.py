"""The friction solver of a benchmark process, chosen by ``COOPT_BENCH_FRICTION_SOLVER``.

Unset, a benchmark uses the library's default (``newton``,
:func:`coopt_soft_fem.fem.contact.newton_friction`); ``COOPT_BENCH_FRICTION_SOLVER=schedule python
bench/soft_fem/bench_reduction.py ...`` runs every model it builds (full and reduced order) with the
one-shot schedule instead. Cached full-order runs and recorded results carry the solver's name
(:func:`tag`), so that the two never mix.
"""

from __future__ import annotations

import os

from coopt_soft_fem.fem.contact import FRICTION_SOLVERS, ContactParams

ENV = "COOPT_BENCH_FRICTION_SOLVER"


def solver() -> str:
    """The solver named by :data:`ENV` (default: ``ContactParams``'s own)."""
    name = os.environ.get(ENV, ContactParams.solver)
    if name not in FRICTION_SOLVERS:
        raise SystemExit(f"{ENV}={name!r} is not a friction solver; valid options: {', '.join(FRICTION_SOLVERS)}.")
    return name


def tag() -> str:
    """Suffix of cache files: ``_<solver>``."""
    return f"_{solver()}"


def apply() -> None:
    """Make :data:`ENV`'s solver the default of every ``ContactParams`` built in this process (the
    benchmarks build their parameters in many places, always from the defaults)."""
    fields = list(ContactParams.__dataclass_fields__)
    defaults = list(ContactParams.__init__.__defaults__)
    # __init__'s defaults are those of the fields, in order; every field has one
    defaults[fields.index("solver") - (len(fields) - len(defaults))] = solver()
    ContactParams.__init__.__defaults__ = tuple(defaults)
