"""A scene: the parts of a robot (meshes placed by a rigid transform), their ties and parameters."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from coopt_soft_fem.fem.contact import ContactParams
from coopt_soft_fem.fem.mesh import TetMesh

if TYPE_CHECKING:
    from coopt_soft_fem.reduction.part import PartReduction


@dataclass(frozen=True)
class SimParams:
    """Integrator and interaction parameters (units mm, kg, s).

    Attributes:
        dt: Time step (s).
        rayleigh_mass: Rayleigh damping coefficient on the mass matrix (1/s).
        rayleigh_stiffness: Rayleigh damping coefficient on the stiffness matrix (s).
        gravity: Gravity vector (mm/s^2).
        contact: Floor contact parameters.
        attach_stiffness: Stiffness of the zero-length springs tying attached nodes (mN/mm).
        max_speed: A node faster than this (mm/s) marks the step unstable.
        tangent_every: Reduced models refresh their tangent matrices every this many steps.
    """

    dt: float = 0.01
    rayleigh_mass: float = 0.1
    rayleigh_stiffness: float = 0.1
    gravity: tuple[float, float, float] = (0.0, 0.0, -9800.0)
    contact: ContactParams = field(default_factory=ContactParams)
    attach_stiffness: float = 2.0e4
    max_speed: float = 2.0e4
    tangent_every: int = 1


@dataclass
class Part:
    """One part of a scene.

    Attributes:
        mesh: The part's mesh in its own frame.
        rotation: Rotation placing it in the world.
        translation: Translation placing it in the world.
        regulator: Pressure regulator driving its chambers (-1: none).
        reduction: Reduced basis and integration domain (reduced models only).
        fixed: Local indices of clamped nodes (full-order models only).
    """

    mesh: TetMesh
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    regulator: int = -1
    reduction: PartReduction | None = None
    fixed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def rest_world(self) -> np.ndarray:
        """Rest node positions in the world frame."""
        return self.mesh.nodes @ np.asarray(self.rotation).T + np.asarray(self.translation)


@dataclass
class Scene:
    """Parts, attachments (``(part_a, node_a, part_b, node_b)``), regulator count and parameters."""

    parts: list[Part]
    attachments: list[tuple[int, int, int, int]] = field(default_factory=list)
    n_regulators: int = 1
    params: SimParams = field(default_factory=SimParams)


def rot_z(angle: float) -> np.ndarray:
    """Rotation by ``angle`` radians about +z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
