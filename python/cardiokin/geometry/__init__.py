"""Mesh generators: structured tet splits, the paper's LV cylinder and thick sheet."""

from cardiokin.geometry.cylinder import cylinder_for_vertices, lv_cylinder
from cardiokin.geometry.sheet import thick_sheet
from cardiokin.geometry.structured import (
    boundary_triangles,
    hex_grid_tets,
    orient_positive,
    tet_faces,
)

__all__ = ["boundary_triangles", "cylinder_for_vertices", "hex_grid_tets", "lv_cylinder",
           "orient_positive", "tet_faces", "thick_sheet"]
