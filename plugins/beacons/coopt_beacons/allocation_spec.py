"""Resolve an allocation given in a config: a handcrafted style, a JSON file, or a list of ints."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from coopt_beacons.space import BeaconGridSpace
from coopt_core.errors import ConfigError

HANDCRAFTED = ("dense", "sparse", "dense_interleaved", "sparse_interleaved")


def resolve_allocation(space: BeaconGridSpace, spec: str | Sequence[int]) -> tuple[np.ndarray, str]:
    """Turn ``spec`` into a validated allocation and a label.

    Args:
        space: The beacon space.
        spec: ``"dense"`` / ``"sparse"`` (handcrafted like the paper's A / B, zoned channels; add
            ``"_interleaved"`` for the frequency-reuse layout), the path of a JSON
            file (a run's ``designs/best.json``, a design as written by the space, or a plain list),
            or a list of ``L`` ints.
    """
    if isinstance(spec, str):
        if spec in HANDCRAFTED:
            style, _, layout = spec.partition("_")
            letter = "A" if style == "dense" else "B"
            return space.handcrafted(style, layout=layout or "zoned"), f"handcrafted {letter}-like ({spec})"
        path = Path(spec).expanduser()
        if not path.is_file():
            from coopt_core.errors import did_you_mean

            raise ConfigError(
                f"Allocation '{spec}' is neither a handcrafted style nor an existing JSON file."
                f"{did_you_mean(spec, HANDCRAFTED)} Valid styles: 'dense', 'sparse', 'dense_interleaved', "
                f"'sparse_interleaved'; or a path to a run's "
                f"designs/best.json."
            )
        return space.read_design(str(path)), f"from {path}"
    return space.validate(np.asarray(list(spec))), "given"
