"""Outputs: atomic file writes and ParaView (VTU + PVD) time series."""

from cardiokin.io.atomic import atomic_path, write_bytes, write_csv, write_json, write_text
from cardiokin.io.series import SeriesWriter

__all__ = ["SeriesWriter", "atomic_path", "write_bytes", "write_csv", "write_json",
           "write_text"]
