"""What every figure shares: its own Agg canvas, the atomic PNG write, the x–z projection
of shaded triangles, and the mm³ → mL factor.

Figures are drawn on their own Agg canvas, not through pyplot, so drawing one changes no
global matplotlib state and nothing is left open after a plot.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cardiokin.io.atomic import atomic_path
from cardiokin.units import MM3_PER_ML

__all__ = ["MM3_PER_ML", "new_figure", "save_png", "shaded_triangles"]



def new_figure(width: float, height: float) -> Figure:
    """A figure of `width` × `height` inches on its own Agg canvas."""
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Figure, out_png: str | os.PathLike[str], dpi: int) -> Path:
    """Writes `fig` as a PNG atomically; returns the path."""
    path = Path(out_png)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return path


def shaded_triangles(points: np.ndarray, triangles: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Triangles projected to x–z, back to front for a viewer at −y, with a shade each."""
    tri = points[triangles]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normals, axis=1)
    shade = np.abs(normals[:, 1]) / np.where(length > 0, length, 1.0)  # facing the viewer
    order = np.argsort(-tri[:, :, 1].mean(axis=1))  # farthest (largest y) first
    return tri[order][:, :, [0, 2]], shade[order]
