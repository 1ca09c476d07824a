"""A reduced part: POD basis plus ECSW integration domain, stored in the part's own frame."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coopt_core.errors import ConfigError
from coopt_soft_fem.fem.mesh import TetMesh


@dataclass
class PartReduction:
    """Reduced basis and integration domain of one part.

    Attributes:
        basis: ``(n, 3, m)`` orthonormal displacement modes in the part frame.
        elements: Indices of the kept tetrahedra.
        weights: Their ECSW weights (> 0).
        mesh_key: :meth:`TetMesh.key` of the mesh it was built for.
        info: Tolerances, singular values, residuals and other build facts.
    """

    basis: np.ndarray
    elements: np.ndarray
    weights: np.ndarray
    mesh_key: str
    info: dict = field(default_factory=dict)

    @property
    def num_modes(self) -> int:
        """Number of reduced coordinates."""
        return int(self.basis.shape[2])

    @classmethod
    def identity(cls, mesh: TetMesh) -> PartReduction:
        """All modes (identity basis) and all elements with weight 1: the full model in reduced form."""
        n = mesh.num_nodes
        return cls(np.eye(3 * n).reshape(n, 3, 3 * n), np.arange(mesh.num_tets), np.ones(mesh.num_tets),
                   mesh.key(), {"kind": "identity"})

    def rotated(self, rotation: np.ndarray) -> np.ndarray:
        """The basis with each node's 3-vector rotated by ``rotation`` (the thesis's eq. for slot i)."""
        return np.einsum("ij,njm->nim", np.asarray(rotation), self.basis)

    def check_mesh(self, mesh: TetMesh) -> None:
        """Raise :class:`ConfigError` unless this reduction was built for ``mesh``."""
        if mesh.key() != self.mesh_key:
            raise ConfigError(
                f"Reduction built for mesh {self.mesh_key} cannot be used with mesh {mesh.key()} "
                f"({mesh.name}); rebuild it for this geometry (python -m coopt_soft_fem.build_reductions)."
            )

    def save(self, path: str | Path) -> None:
        """Write an ``.npz`` (arrays plus JSON metadata; no pickles)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(tmp, basis=self.basis, elements=self.elements, weights=self.weights,
                            meta=np.array(json.dumps({"mesh_key": self.mesh_key, "info": self.info})))
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> PartReduction:
        """Read a file written by :meth:`save`."""
        try:
            with np.load(Path(path), allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                return cls(z["basis"], z["elements"], z["weights"], meta["mesh_key"], meta["info"])
        except (OSError, KeyError, ValueError) as exc:
            raise ConfigError(f"Cannot read reduction file '{path}': {exc}.") from None
