"""python -m coopt_core == coopt."""

from coopt_core.cli import console

console()
