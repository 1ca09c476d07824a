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
        max_accel: A step that changes a node's velocity by more than ``max_accel * dt`` (mm/s^2;
            default about 20 g: the crawler's steps stay under 210 mm/s of change per 10 ms, a
            diverged linearised step reaches 1e4) has diverged.
        max_halvings: Full-order models retry a diverged step (too fast, too sudden, or an inverted
            element) as two half steps, recursively this many times, before flagging it.
        tangent_every: Reduced models refresh their tangent matrices every this many steps.
        row_precision: Reduced models: precision of the element rows and their products (the bulk
            of a step; the rest is double): ``"single"``, ``"double"``, or ``"auto"`` (single for
            reduced bases, double for full ones such as ``PartReduction.identity``). Single rows
            make a 6-leg step about 1.4x faster and move its nodes by ~1e-5 mm over 20 s.
    """

    dt: float = 0.01
    rayleigh_mass: float = 0.1
    rayleigh_stiffness: float = 0.1
    gravity: tuple[float, float, float] = (0.0, 0.0, -9800.0)
    contact: ContactParams = field(default_factory=ContactParams)
    attach_stiffness: float = 2.0e4
    max_speed: float = 2.0e4
    max_accel: float = 2.0e5
    max_halvings: int = 4
    tangent_every: int = 1
    row_precision: str = "auto"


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


@dataclass(frozen=True)
class Tie:
    """A zero-length spring from a node of one part to a point of another part.

    The point is a weighted sum of part ``b``'s nodes (the barycentric coordinates of a point inside
    one of its elements, or a single node with weight 1), so the spring's stretch
    ``x_a - sum_i w_i x_{b_i}`` is linear in the positions and a rigid motion of both parts leaves
    it unchanged.

    Attributes:
        part_a: Part of the tied node.
        node_a: The tied node (local index in ``part_a``).
        part_b: Part holding the point.
        nodes_b: Nodes of ``part_b`` spanning the point.
        weights_b: Their weights (summing to 1).
    """

    part_a: int
    node_a: int
    part_b: int
    nodes_b: tuple[int, ...]
    weights_b: tuple[float, ...]


@dataclass
class Scene:
    """Parts, attachments, regulator count and parameters.

    ``attachments`` holds node-to-node ties ``(part_a, node_a, part_b, node_b)`` and
    :class:`Tie` objects (node-to-point); :meth:`ties` gives all of them as :class:`Tie`.
    """

    parts: list[Part]
    attachments: list[tuple[int, int, int, int] | Tie] = field(default_factory=list)
    n_regulators: int = 1
    params: SimParams = field(default_factory=SimParams)

    def ties(self) -> list[Tie]:
        """Every attachment as a :class:`Tie`."""
        return [a if isinstance(a, Tie) else Tie(int(a[0]), int(a[1]), int(a[2]), (int(a[3]),), (1.0,))
                for a in self.attachments]

    def tie_matrix(self, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ties as a sparse node matrix ``J (ties x nodes)``: stretch ``d = J x - J x_rest``.

        Args:
            offsets: First global node index of each part.

        Returns:
            COO ``(rows, cols, values)`` of ``J``.
        """
        rows, cols, vals = [], [], []
        for r, t in enumerate(self.ties()):
            rows.append(r)
            cols.append(offsets[t.part_a] + t.node_a)
            vals.append(1.0)
            for n, w in zip(t.nodes_b, t.weights_b):
                rows.append(r)
                cols.append(offsets[t.part_b] + n)
                vals.append(-float(w))
        return np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64), np.asarray(vals)


def rot_z(angle: float) -> np.ndarray:
    """Rotation by ``angle`` radians about +z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
