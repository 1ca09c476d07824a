"""Named reduction recipes beyond the thesis's single pair of tolerances.

The default reduction is the thesis's recipe: POD tolerance ``sim.mode_tol`` and ECSW tolerance
``sim.hyper_tol`` for both parts, from hypercube snapshots of three designs. A preset fixes per-part
tolerances, the number of ECSW training states and extra snapshots, so that a reduction measured in
``docs/soft_fem_results.md`` is one name away (``sim.preset=accurate``).
"""

from __future__ import annotations

from dataclasses import dataclass

from coopt_core.errors import ConfigError, did_you_mean


@dataclass(frozen=True)
class PartRecipe:
    """How one part is reduced.

    Attributes:
        mode_tol: POD tolerance (discarded singular-value energy).
        hyper_tol: ECSW stopping tolerance (ignored with ``ecsw_states=0``).
        ecsw_states: Snapshot states ECSW trains on; 0 keeps every element at weight 1.
    """

    mode_tol: float
    hyper_tol: float
    ecsw_states: int = 120


@dataclass(frozen=True)
class ReductionPreset:
    """A named recipe for the leg and disk reductions.

    Attributes:
        name: The preset's name (``sim.preset``).
        description: What it is for and what it was measured to do.
        leg: The leg's recipe.
        disk: The disk's recipe.
        gait_snapshots: Random crawling gaits (:func:`~coopt_soft_fem.reduction.snapshots.random_gait_runs`,
            6 s each at full order) added to the hypercube snapshots; 0 for none.
    """

    name: str
    description: str
    leg: PartRecipe
    disk: PartRecipe
    gait_snapshots: int = 0


PRESETS: dict[str, ReductionPreset] = {
    "accurate": ReductionPreset(
        "accurate",
        "139 leg modes / 614 ECSW elements, 91 disk modes / every element, from the hypercube snapshots "
        "plus 10 random crawling gaits: relative RMS node error 0.28-0.92% on the four 6-s test animations "
        "and 0.44-1.03% over 20 s, 20-s crawl distances within 2.6% of full order, at 1/4-1/9 of the "
        "full-order cost (the default reduction: 4.7-9.8%, 58-83x faster)",
        leg=PartRecipe(3e-4, 1e-4, 400),
        disk=PartRecipe(1e-4, 1e-3, 0),
        gait_snapshots=10,
    ),
}


def get_preset(name: str, key: str = "sim.preset") -> ReductionPreset:
    """The preset called ``name``.

    Raises:
        ConfigError: An unknown name, with the valid ones (``key`` names the setting).
    """
    if name not in PRESETS:
        raise ConfigError(f"{key} '{name}' is not a reduction preset.{did_you_mean(name, PRESETS)} "
                          f"Valid options: {', '.join(PRESETS)} (or null for the thesis's recipe with "
                          "sim.mode_tol and sim.hyper_tol).")
    return PRESETS[name]


__all__ = ["PRESETS", "PartRecipe", "ReductionPreset", "get_preset"]
