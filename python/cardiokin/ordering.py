"""The solver's vertex numbering: the reverse Cuthill–McKee order of the mesh
(`cardiokin_core::reorder`), so that a region's members lie close together in memory.

A `VertexOrder` is applied where data enters the core and undone where it leaves
(`cardiokin.simulation.Simulation`, the viewer's model): users keep their own numbering.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from cardiokin import _core
from cardiokin.errors import MeshError

IntArray = npt.NDArray[np.int64]

#: How the core names a vertex in its messages ("vertex 12", "sliding vertex 7").
_VERTEX_IN_MESSAGE = re.compile(r"\bvertex (\d+)")


@dataclass(frozen=True, eq=False)
class VertexOrder:
    """A bijection of vertex indices: internal vertex i is user vertex `user_of_internal[i]`;
    user vertex u is internal vertex `internal_of_user[u]`."""

    user_of_internal: IntArray
    internal_of_user: IntArray

    @classmethod
    def of_mesh(cls, n_vertices: int, tets: npt.ArrayLike) -> VertexOrder:
        """The reverse Cuthill–McKee order of a tet mesh (deterministic: the mesh alone
        decides it)."""
        try:
            order = _core.vertex_order(n_vertices, np.asarray(tets, dtype=np.int64))
        except ValueError as exc:
            raise MeshError(f"cannot order the vertices: {exc}") from exc
        return cls.from_order(np.asarray(order, dtype=np.int64))

    @classmethod
    def identity(cls, n_vertices: int) -> VertexOrder:
        return cls.from_order(np.arange(n_vertices, dtype=np.int64))

    @classmethod
    def from_order(cls, order: IntArray) -> VertexOrder:
        inverse = np.empty_like(order)
        inverse[order] = np.arange(len(order), dtype=np.int64)
        return cls(order, inverse)

    def to_internal(self, per_vertex: npt.ArrayLike) -> np.ndarray:
        """Per-vertex values (rows) in user order → internal order."""
        return np.ascontiguousarray(np.asarray(per_vertex)[self.user_of_internal])

    def to_user(self, per_vertex: npt.ArrayLike) -> np.ndarray:
        """Per-vertex values (rows) in internal order → user order."""
        return np.ascontiguousarray(np.asarray(per_vertex)[self.internal_of_user])

    def renumber(self, indices: npt.ArrayLike) -> IntArray:
        """User vertex indices (tets, triangles, index lists, any shape) → internal ones."""
        index = np.asarray(indices, dtype=np.int64)
        bad = index[(index < 0) | (index >= len(self.internal_of_user))]
        if bad.size:
            raise MeshError(f"vertex {bad.flat[0]} does not exist (the mesh has "
                            f"{len(self.internal_of_user)} vertices)")
        return self.internal_of_user[index]

    def user_message(self, message: str) -> str:
        """A core message with every vertex it names given by its user index."""
        n = len(self.user_of_internal)

        def user(match: re.Match[str]) -> str:
            i = int(match.group(1))
            return f"vertex {self.user_of_internal[i]}" if i < n else match.group(0)

        return _VERTEX_IN_MESSAGE.sub(user, message)
